"""A smoke run of ``python -m benchmarks.paper --quick`` on the bundled sample (three CMU trials): every figure is
written, and the connectable count it reports equals the pair-wise core's on the same pairs."""
from __future__ import annotations

import csv
import json

from benchmarks.paper.__main__ import main
from benchmarks.paper.library import load_library, random_pairs
from wtsj_core import l_eps_join

from .mocap_helpers import SAMPLE


def expected_pairs(pairs) -> bool:
    """The sample's three trials give its three pairs."""
    return sorted(tuple(s.split("/")[-1] for s in pair) for pair in pairs) == [
        ("02_01", "02_02"), ("02_01", "02_03"), ("02_02", "02_03")]

OPTIONS = ["--quick", "--library", str(SAMPLE), "--min-frames", "100", "--pairs", "3", "--cost-pairs", "3"]
FILES = ["fig12_shift_distances", "fig15_pair_distances", "fig13_connectable_over_eps", "fig14_connectable_over_l",
         "fig16_matrix_over_eps", "fig17_matrix_over_l", "fig18_delta", "fig19_filtering_over_eps",
         "fig20_filtering_over_l", "fig21_refinement_over_eps", "fig22_refinement_over_l", "table2_query"]


def test_quick_run_writes_every_figure_and_counts_what_the_core_counts(tmp_path, capsys):
    assert main(["--out", str(tmp_path), *OPTIONS]) == 0
    printed = capsys.readouterr().out
    assert "answers that differed between variants: 0" in printed
    for name in FILES:
        assert (tmp_path / f"{name}.png").stat().st_size > 1000, name
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["pairs"] == 3 and summary["mismatches"] == 0
    with open(tmp_path / "fig13_14_connectable.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 12
    default = next(r for r in rows if r["axis"] == "eps" and float(r["value"]) == 0.25)
    library = load_library([f"dir:{SAMPLE}"], window=(100, 3000))
    pairs = random_pairs(library.ids, 3, 0)
    assert len(pairs) == 3 and expected_pairs(pairs)
    expected = sum(bool(l_eps_join(library.features[a], library.features[b], 0.25, 60)) for a, b in pairs)
    assert int(default["connectable"]) == expected > 0
    with open(tmp_path / "table2_query.csv", newline="") as handle:
        table = list(csv.DictReader(handle))
    assert all(0 < float(r["time_scale"]) for r in table)
