"""Transition families against bundles a person sees: labelled by hand on real pairs, CMU and Bandai.

Each pair's bundles were read off its matching-matrix picture (``wtsj plot pair A B``): every
separate streak of connections, by where it starts, as (P frame, Q frame) at 120 fps. A
connection belongs to the bundle whose start it lies within :data:`NEAR` frames of, on both axes.
The families of :func:`wtsj_core.connection_families` must be exactly these bundles: separate
streaks apart, the near-copies of one streak together.
"""
from __future__ import annotations

import tarfile

import numpy as np
import pytest

from wtsj_core import connection_families, family_tolerance, l_eps_join
from wtsj_core.mocap import load_features

from .mocap_helpers import SAMPLE, SHARED_CMU

NEAR = 12  # frames: how far from a bundle's start (as read off the picture) its connections start
BANDAI2 = SHARED_CMU.parent / "bvh" / "bandai2.tar.xz"

# Three streaks: the half-overlap rule used to chain them into one family.
CMU_02_01_02_02 = [(200, 78), (140, 135), (73, 197)]
# Sixteen streaks over four gait-cycle rows; one of them holds six near-copies, three hold two
# to four.
BANDAI_TURN_LEFT_002_WALK_019 = [
    (0, 35), (0, 167), (0, 291), (0, 674), (27, 585), (78, 0), (157, 581), (294, 584), (425, 705),
    (426, 320), (427, 63), (429, 585), (473, 0), (488, 261), (552, 830), (556, 583)]


def _connections(P, Q) -> np.ndarray:
    rows = np.array([(c.p_start, c.p_end, c.q_start, c.q_end) for c in l_eps_join(P, Q, 0.25, 60)], dtype=np.int64)
    return rows.reshape(-1, 4)


def _hand_bundles(rows: np.ndarray, starts) -> list[int]:
    labels = []
    for p0, _, q0, _ in rows:
        near = [k for k, (p, q) in enumerate(starts) if abs(p0 - p) <= NEAR and abs(q0 - q) <= NEAR]
        assert len(near) == 1, f"connection starting at ({p0}, {q0}) is in {len(near)} hand-labelled bundles"
        labels.append(near[0])
    return labels


def _same_partition(families, labels) -> None:
    as_sets = lambda ids: sorted(sorted(np.flatnonzero(np.asarray(ids) == v).tolist()) for v in set(ids))  # noqa: E731
    assert as_sets(families) == as_sets(labels)


def test_cmu_walks_split_into_the_three_bundles_a_plot_shows():
    P = load_features(SAMPLE / "subjects" / "02" / "02_01.amc", frame_rate=120.0)
    Q = load_features(SAMPLE / "subjects" / "02" / "02_02.amc", frame_rate=120.0)
    rows = _connections(P, Q)
    assert len(rows) == 41
    labels = _hand_bundles(rows, CMU_02_01_02_02)
    assert sorted(np.bincount(labels).tolist()) == [5, 12, 24]
    _same_partition(connection_families(rows, family_tolerance(120)), labels)


@pytest.fixture(scope="module")
def bandai_pair():
    wanted = ("dataset-2_walk-turn-left_youthful_002.bvh", "dataset-2_walk_youthful_019.bvh")
    found = {}
    with tarfile.open(BANDAI2) as archive:  # the two files only, read from the shared archive
        for member in archive:
            name = member.name.rsplit("/", 1)[-1]
            if name in wanted:
                found[name] = archive.extractfile(member).read()
            if len(found) == len(wanted):
                break
    return [found[name] for name in wanted]


def test_bandai_walks_split_into_the_sixteen_bundles_a_plot_shows(bandai_pair, tmp_path):
    paths = []
    for k, data in enumerate(bandai_pair):
        path = tmp_path / f"{k}.bvh"
        path.write_bytes(data)
        paths.append(path)
    rows = _connections(*(load_features(path, frame_rate=120.0) for path in paths))
    assert len(rows) == 28
    labels = _hand_bundles(rows, BANDAI_TURN_LEFT_002_WALK_019)
    assert max(np.bincount(labels)) == 6
    _same_partition(connection_families(rows, family_tolerance(120)), labels)


def test_the_readers_show_one_transition_per_bundle(sample_results, cli):
    import json

    code, text, err = cli("query", "02_01", "--out", sample_results, "--distinct", "--format", "json")
    assert code == 0, err
    rows = json.loads(text)
    rows = rows["connections"] if isinstance(rows, dict) else rows
    to_02 = [row for row in rows if str(row.get("seq", "")).endswith("02_02")]
    assert len(to_02) == len(CMU_02_01_02_02)
    starts = sorted((row["query_start"], row["seq_start"]) for row in to_02)
    assert [k for k in range(3) if any(abs(p - starts[k][0]) <= NEAR and abs(q - starts[k][1]) <= NEAR
                                       for p, q in CMU_02_01_02_02)] == [0, 1, 2]
