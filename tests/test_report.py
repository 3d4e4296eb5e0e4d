"""The report's data and its command, without a browser: equal to the readers, errors in one line.

The browser side (pages, clicks, players) is in ``test_report_browser.py``.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, strategies as st

from jobs.report.library_map import pair_summary, similarity_order
from jobs.report.site import build_report


def _js_payload(path: Path, call: str):
    text = path.read_text()
    assert text.startswith(call + "(")
    return json.loads("[" + text[len(call) + 1:text.rindex(");")] + "]")


def _site_connections(site: Path, ids: list[str]) -> pd.DataFrame:
    """Every connection in the site's tiles, as (seq_a, seq_b, intervals, family, representative)."""
    rows = []
    for tile in sorted((site / "data" / "tiles").glob("*.js")):
        key, pairs = _js_payload(tile, "WTSJ.tile")
        for a, b, flat in pairs:
            assert f"{a // _library(site)['tile_side']}-{b // _library(site)['tile_side']}" == key
            for k in range(0, len(flat), 6):
                rows.append((ids[a], ids[b], *flat[k:k + 6]))
    return pd.DataFrame(rows, columns=["seq_a", "seq_b", "a_start", "a_end", "b_start", "b_end", "family",
                                       "representative"])


def _library(site: Path) -> dict:
    return _js_payload(site / "data" / "library.js", "WTSJ.library")[0]


def _oriented(conns: pd.DataFrame) -> pd.DataFrame:
    """The readers' rows with the sequences in sorted order (the site's orientation)."""
    swap = conns.seq_a > conns.seq_b
    out = conns.copy()
    for x, y in (("seq_a", "seq_b"), ("a_start", "b_start"), ("a_end", "b_end")):
        out.loc[swap, x], out.loc[swap, y] = conns.loc[swap, y], conns.loc[swap, x]
    out["representative"] = out.representative.astype(int)
    columns = ["seq_a", "seq_b", "a_start", "a_end", "b_start", "b_end", "family", "representative"]
    return out[columns].astype({c: np.int64 for c in columns[2:]}).sort_values(columns).reset_index(drop=True)


def test_the_site_holds_every_connection_the_readers_give_once(walk_results, tmp_path):
    from jobs.results import library_connections, resolve_run, run_table

    summary = build_report(walk_results, tmp_path / "site", featured=0)
    library = _library(tmp_path / "site")
    ids = [s["id"] for s in library["sequences"]]
    params = resolve_run(walk_results)
    assert ids == sorted(params.library)
    want = _oriented(library_connections(walk_results, params))
    got = _site_connections(tmp_path / "site", ids)
    got = got.sort_values(list(got.columns)).reset_index(drop=True)
    pd.testing.assert_frame_equal(got, want, check_dtype=False)
    assert summary.connections == len(want) and summary.pairs == 6 and summary.featured == ()
    # The overview: the run's own counts and stages, and the broken file with the job's reason.
    run = run_table(walk_results).iloc[-1]
    assert library["run"]["run_id"] == run.run_id
    for key in ("pairs_considered", "pairs_after_filter", "connectable_pairs", "connections"):
        assert library["run"][key] == int(run[key])
    assert [s["stage"] for s in library["run"]["stages"]] == [s["stage"] for s in run.stages]
    assert [(q["id"], q["status"]) for q in library["quarantined"]] == [("broken", "error")]
    from jobs.results import library_state

    assert library["quarantined"][0]["error"] == library_state(walk_results).current.loc["broken"].error
    assert {s["rig"] for s in library["sequences"]} == {"BVH rig 1 (27 joints, root joint_Root)"}
    assert all(s["source_frame_rate"] == pytest.approx(30.0, abs=1e-3) for s in library["sequences"])


def test_a_featured_pair_has_its_matrix_cuts_and_splices(walk_results, tmp_path, cli):
    from jobs.results import read_features, resolve_run
    from wtsj_core import best_cut, best_path

    site = tmp_path / "site"
    summary = build_report(walk_results, site, featured=1, players=2)
    assert len(summary.featured) == 1 and summary.players == 2
    key = summary.featured[0]
    data = _js_payload(site / "pairs" / key / "pair.js", "WTSJ.featured")[0]
    ids = [s["id"] for s in _library(site)["sequences"]]
    a, b = (ids[int(k)] for k in key.split("-"))
    params = resolve_run(walk_results)
    features = read_features(walk_results, [a, b], versions=params.library, runs=params.state.done_runs)
    for family in data["families"]:  # the cut of each family's representative, by the core's own path
        path, _ = best_path(features[a], features[b], tuple(family["connection"]), params.eps)
        assert family["cut"] == list(best_cut(features[a], features[b], path))
    assert (site / "pairs" / key / "matrix.png").read_bytes()[:4] == b"\x89PNG"
    longest = sorted(data["families"], key=lambda f: (-f["score"], f["family"]))[:2]
    assert [s["family"] for s in data["splices"]] == [f["family"] for f in longest]
    for splice in data["splices"]:
        assert splice["seam"] in splice["frames"]
        made = tmp_path / f"cli-{splice['family']}.bvh"  # the file wtsj splice writes for that family
        code, _, err = cli("splice", a, b, "--out", walk_results, "--family", splice["family"], "-o", made)
        assert code == 0, err
        assert (site / "pairs" / key / splice["file"]).read_bytes() == made.read_bytes()


def test_wtsj_report_refuses_a_file_or_a_foreign_folder_and_replaces_an_earlier_report(sample_results, tmp_path,
                                                                                       cli):
    target = tmp_path / "notes.txt"
    target.write_text("mine")
    code, _, err = cli("report", "--out", sample_results, "-o", target)
    assert code == 1 and "is a file" in err and len(err.strip().splitlines()) == 1
    foreign = tmp_path / "photos"
    foreign.mkdir()
    (foreign / "cat.jpg").write_bytes(b"meow")
    code, _, err = cli("report", "--out", sample_results, "-o", foreign)
    assert code == 1 and "holds other files" in err and (foreign / "cat.jpg").read_bytes() == b"meow"
    site = tmp_path / "site"
    for _ in range(2):  # the second run replaces the first report
        code, out, err = cli("report", "--out", sample_results, "-o", site, "--featured", "0")
        assert code == 0, err
    assert (site / "index.html").is_file() and not (site / "pairs").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "photos", "site"]  # nothing left over
    code, _, err = cli("report", "--out", sample_results, "-o", site, "--pair", "02_01", "02_99")
    assert code == 1 and "unknown sequence" in err
    code, _, err = cli("report", "--out", sample_results, "-o", site, "--pair", "02_01", "02_03")
    assert code == 1 and "no connections to show" in err
    code, _, err = cli("report", "--out", tmp_path / "nothing-here", "-o", site)
    assert code == 1 and "Traceback" not in err


@st.composite
def _connections(draw):
    n = draw(st.integers(2, 9))
    pairs = sorted(draw(st.sets(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1))
                                .filter(lambda p: p[0] < p[1]), max_size=20)))
    rows = []
    for a, b in pairs:
        for _ in range(draw(st.integers(1, 4))):
            s, t = draw(st.integers(0, 50)), draw(st.integers(0, 50))
            rows.append((a, b, s, s + draw(st.integers(0, 30)), t, t + draw(st.integers(0, 30)),
                         draw(st.integers(0, 3)), 0))
    rows.sort()
    names = ("a", "b", "a_start", "a_end", "b_start", "b_end", "family", "representative")
    return n, {k: np.array([r[i] for r in rows], dtype=np.int64) for i, k in enumerate(names)}


@given(_connections())
def test_pair_summary_equals_a_plain_group_by(drawn):
    _, conns = drawn
    got = pair_summary(conns)
    frame = pd.DataFrame(conns)
    frame["score"] = np.minimum(frame.a_end - frame.a_start, frame.b_end - frame.b_start) + 1
    want = frame.groupby(["a", "b"]).agg(connections=("score", "size"), families=("family", "max"),
                                         score=("score", "max")).reset_index()
    for column in ("a", "b", "connections", "score"):
        assert got[column].tolist() == want[column].tolist()
    assert got["families"].tolist() == (want.families + 1).tolist()


@given(st.lists(st.integers(2, 6), min_size=2, max_size=5), st.randoms(use_true_random=False))
def test_sequences_that_connect_only_within_their_group_sit_together_on_the_map(sizes, rng):
    n = sum(sizes)
    labels = np.repeat(np.arange(len(sizes)), sizes)
    shuffled = np.array(rng.sample(range(n), n))  # sequence numbers carry no hint of the groups
    group = labels[np.argsort(shuffled)]
    a, b, counts = [], [], []
    for i in range(n):
        for j in range(i + 1, n):
            if group[i] == group[j]:
                a.append(i), b.append(j), counts.append(rng.randint(1, 50))
    pairs = {"a": np.array(a), "b": np.array(b), "connections": np.array(counts)}
    order = similarity_order(n, pairs)
    assert sorted(order.tolist()) == list(range(n))
    runs = np.count_nonzero(np.diff(group[order]) != 0) + 1
    assert runs == len(sizes)


@pytest.mark.processes
def test_two_reports_written_into_one_folder_at_once_leave_one_whole_report(sample_results, tmp_path):
    import subprocess
    import sys

    site = tmp_path / "site"
    command = [sys.executable, "-m", "jobs.cli", "report", "--out", str(sample_results), "-o", str(site)]
    root = Path(__file__).resolve().parents[1]
    for _ in range(2):
        writers = [subprocess.Popen(command, cwd=root, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                   for _ in range(3)]
        results = [w.communicate(timeout=300) for w in writers]
        assert [w.returncode for w in writers] == [0, 0, 0], [r[1] for r in results]
        library = _library(site)
        tiles = {f"{a // library['tile_side']}-{b // library['tile_side']}"
                 for a, b in zip(library["pairs"]["a"], library["pairs"]["b"])}
        assert {p.stem for p in (site / "data" / "tiles").glob("*.js")} == tiles
        for key in library["featured"]:
            assert (site / "pairs" / key / "pair.js").is_file()
        assert sorted(p.name for p in tmp_path.iterdir()) == ["site"]  # no half-built or old folders left


def test_sites_moved_into_one_folder_at_the_same_moment_all_land_and_leave_nothing_behind(tmp_path):
    import threading

    from jobs.report.site import move_into_place

    dest = tmp_path / "site"
    for _ in range(20):
        works = []
        for k in range(8):
            work = tmp_path / f".site.work{k}"
            (work / "data").mkdir(parents=True)
            (work / "data" / "library.js").write_text(str(k))
            (work / "index.html").write_text(str(k))
            works.append(work)
        start = threading.Barrier(len(works))
        failures = []

        def move(work):
            start.wait()
            try:
                move_into_place(work, dest)
            except Exception as exc:  # noqa: BLE001  (collected: the test fails on any)
                failures.append(exc)

        threads = [threading.Thread(target=move, args=(w,)) for w in works]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert failures == []
        assert (dest / "index.html").read_text() == (dest / "data" / "library.js").read_text()  # one whole site
        assert sorted(p.name for p in tmp_path.iterdir()) == ["site"]
