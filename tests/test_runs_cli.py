"""``wtsj runs``: the runs log of a results folder, its stages, and one-line errors."""
from __future__ import annotations

import json

from jobs.results import read_table

STAGES = ["plan", "ingest", "summarize", "grid", "filter + join + write", "mark joined"]


def test_runs_lists_the_done_run_with_its_counts(sample_results, sample_expected, cli):
    code, out, err = cli("runs", "--out", sample_results)
    assert code == 0 and err == ""
    header, *rows = out.strip().splitlines()
    assert header.split()[:3] == ["run", "status", "started"] and len(rows) == 1
    done = read_table(sample_results, "runs").query("status == 'done'").iloc[0]
    cells = rows[0].split()
    assert cells[0] == done.run_id and cells[1] == "done"
    connections = sum(len(v) for v in sample_expected.values())
    assert cells[-1] == str(connections) and cells[-2] == str(done.connectable_pairs)


def test_runs_with_stages_and_as_json(sample_results, cli):
    code, out, _ = cli("runs", "--out", sample_results, "--stages")
    assert code == 0
    names = [line.strip().split("  ")[0] for line in out.splitlines() if line.startswith("    ")][1:]
    assert names == STAGES
    code, out, _ = cli("runs", "--out", sample_results, "--format", "json")
    records = json.loads(out)
    assert code == 0 and len(records) == 1 and records[0]["status"] == "done"
    assert [s["stage"] for s in records[0]["stages"]] == STAGES
    assert 0 < sum(s["seconds"] for s in records[0]["stages"]) <= records[0]["seconds"]
    code, one, _ = cli("runs", records[0]["run_id"], "--out", sample_results)
    assert code == 0 and "filter + join + write" in one


def test_runs_errors_are_one_line(sample_results, tmp_path, cli):
    code, _, err = cli("runs", "nope", "--out", sample_results)
    assert code == 1 and err.strip().splitlines() == [f"wtsj: no run 'nope' in {sample_results}"]
    (tmp_path / "notes.txt").write_text("not a results folder")
    code, _, err = cli("runs", "--out", tmp_path)
    assert code == 1 and len(err.strip().splitlines()) == 1 and err.startswith("wtsj: ")
