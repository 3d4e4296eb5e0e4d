"""The README's "Tables" snippets (delta-rs + DuckDB), run against a real results folder."""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from jobs.results import read_table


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
def results(sample_results) -> Path:
    return sample_results


def test_the_tables_section_has_the_delta_rs_and_duckdb_snippet():
    blocks = section_python_blocks(README.read_text(encoding="utf-8"), "Tables")
    assert blocks, "no ```python block under the README's Tables heading"
    code = "\n".join(blocks)
    assert "library_connections" in code and "duckdb" in code and '"out"' in code
    assert "out/current/connections" in code  # the plain Parquet answer


def test_readme_table_snippets_run_against_real_results(results, sample_expected, tmp_path, monkeypatch, capfd):
    shutil.copytree(results, tmp_path / "out")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__readme__"}
    for k, block in enumerate(section_python_blocks(README.read_text(encoding="utf-8"), "Tables")):
        exec(compile(block, f"README.md (Tables, block {k + 1})", "exec"), namespace)
    printed = capfd.readouterr().out
    for (a, b), rows in sample_expected.items():  # DuckDB's box table: one line per pair
        assert re.search(rf"{a}\s*│\s*{b}\s*│\s*{len(rows)}\b", printed), printed
    conns = namespace["conns"]
    stored = read_table(results, "connections")
    assert len(conns) == len(stored) == sum(len(rows) for rows in sample_expected.values()) > 0
    key = ["seq_a", "seq_b", "a_start", "a_end", "b_start", "b_end"]
    assert sorted(map(tuple, conns[key].to_numpy().tolist())) == sorted(map(tuple, stored[key].to_numpy().tolist()))


def test_readme_core_snippet_runs_and_prints_what_the_naive_reference_finds(monkeypatch, capsys):
    from wtsj_core.mocap import load_features

    from .naive import naive_join_matrix, naive_l_eps_join

    blocks = section_python_blocks(README.read_text(encoding="utf-8"), "The core in Python")
    assert blocks, "no ```python block under the README's core heading"
    monkeypatch.chdir(README.parent)
    namespace: dict = {"__name__": "__readme__"}
    for k, block in enumerate(blocks):
        exec(compile(block, f"README.md (core, block {k + 1})", "exec"), namespace)
    printed = capsys.readouterr().out.splitlines()

    P = load_features(README.parent / "data/sample/subjects/02/02_01.amc")
    Q = load_features(README.parent / "data/sample/subjects/02/02_02.amc")
    expected = sorted(naive_l_eps_join(P, Q, 0.25, 60))
    assert expected, "the snippet's pair should connect"
    shown = sorted(tuple(int(v) for v in line.split()[:5]) for line in printed[: len(expected)])
    assert shown == [(a, b, c, d, min(b - a + 1, d - c + 1)) for a, b, c, d in expected]
    assert sorted((c.p_start, c.p_end, c.q_start, c.q_end) for c in namespace["same"]) == expected
    assert sorted(map(tuple, namespace["rows"].tolist())) == expected
    M = namespace["M"]
    assert printed[-1] == repr(namespace["join_matrix"](M, 5, method="skywave"))
    assert sorted((c.p_start, c.p_end, c.q_start, c.q_end) for c in namespace["join_matrix"](M, 5)) == sorted(
        naive_join_matrix(M, 5))
