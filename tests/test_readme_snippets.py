"""The README's "Tables" snippets (delta-rs + DuckDB), run against a real results folder."""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from jobs.query import read_table

from .test_query import sample_results

README = Path(__file__).resolve().parents[1] / "README.md"


def section_python_blocks(markdown: str, title: str) -> list[str]:
    """The ```python blocks of the section whose heading is ``title`` (up to the next heading of
    the same or a higher level)."""
    lines = markdown.splitlines()
    heading = re.compile(r"^(#+)\s+(.*)$")
    start = level = None
    for k, line in enumerate(lines):
        match = heading.match(line)
        if match and start is None and match.group(2).strip().startswith(title):
            start, level = k + 1, len(match.group(1))
        elif match and start is not None and len(match.group(1)) <= level:
            lines = lines[start:k]
            break
    else:
        lines = lines[start:] if start is not None else []
    return re.findall(r"^```python\n(.*?)^```", "\n".join(lines) + "\n", flags=re.S | re.M)


@pytest.fixture(scope="module")
def results(spark, tmp_path_factory) -> Path:
    return sample_results(spark, tmp_path_factory)


def test_the_tables_section_has_the_delta_rs_and_duckdb_snippet():
    blocks = section_python_blocks(README.read_text(encoding="utf-8"), "Tables")
    assert blocks, "no ```python block under the README's Tables heading"
    code = "\n".join(blocks)
    assert "deltalake" in code and "duckdb" in code and "out/connections" in code


def test_readme_table_snippets_run_against_real_results(results, tmp_path, monkeypatch, capfd):
    shutil.copytree(results / "connections", tmp_path / "out" / "connections")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__readme__"}
    for k, block in enumerate(section_python_blocks(README.read_text(encoding="utf-8"), "Tables")):
        exec(compile(block, f"README.md (Tables, block {k + 1})", "exec"), namespace)
    printed = capfd.readouterr().out
    assert re.search(r"02_01\s*│\s*02_02\s*│\s*41\b", printed), printed  # DuckDB's box table
    conns = namespace["conns"]
    stored = read_table(results, "connections")
    assert len(conns) == len(stored) == 41
    key = ["seq_a", "seq_b", "a_start", "a_end", "b_start", "b_end"]
    assert sorted(map(tuple, conns[key].to_numpy().tolist())) == sorted(map(tuple, stored[key].to_numpy().tolist()))
