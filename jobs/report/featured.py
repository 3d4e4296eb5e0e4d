"""Pairs shown in full: the matching-matrix picture, each family's best cut, and splice players.

A featured pair gets, in ``pairs/<i>-<j>/`` of the site:

- ``matrix.png``: :func:`jobs.serving.plots.pair_figure` with connections coloured by family;
- the splice of its top families (``wtsj splice A B --family F``, the same file), as BVH or AMC
  (with the ASF beside it) for download;
- ``pair.js``: each family's representative and best cut, why a splice could not be made (a
  source file gone or changed since the run, recordings of two rigs), and for each splice the joint positions
  of the player: the frames from ``seconds`` before the cut to ``seconds`` after the blend, at
  most 30 a second, the seam frame always among them.
"""
from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from jobs.results import QueryError, read_features
from jobs.serving.plots import pair_figure
from jobs.serving.preview import drawn_bones, preview_frames
from jobs.serving.splice import default_output, splice_sequences
from wtsj_core import best_cut, best_path, score_and_time_scale

# Why a splice cannot be made (the pair's page shows the message instead of a player).
UNSPLICEABLE = (QueryError, ValueError, OSError)  # ValueError: SpliceError, MocapParseError
# Decimals of the joint positions in a player's data (file units: about 0.1 mm for cm rigs).
POSITION_DECIMALS = 3


@dataclass(frozen=True)
class FeaturedPair:
    """What :func:`write_featured_pair` wrote for one pair.

    Attributes
    ----------
    key : str
        ``"<i>-<j>"``: the two sequence numbers.
    players : int
        Splices with a player.
    problems : tuple of str
        Why the other splices asked for could not be made (a file gone or changed, two rigs).
    files : tuple of str
        Site-relative paths written.
    """

    key: str
    players: int
    files: tuple
    problems: tuple = ()


def pair_key(a: int, b: int) -> str:
    """The site's name of a pair of sequence numbers: ``"<a>-<b>"``."""
    return f"{a}-{b}"


def write_featured_pair(out, catalog, a: int, b: int, rows: dict, site: Path, *, players: int = 3,
                        seconds: float = 2.0, blend_seconds: float = 0.25, features: dict | None = None) -> FeaturedPair:
    """Write the full view of one pair into the site.

    Parameters
    ----------
    out : str or Path
        Results folder.
    catalog : Catalog
        :func:`jobs.report.catalog.read_catalog`.
    a, b : int
        Sequence numbers, ``a < b``; A plays first in the splices.
    rows : dict of str to ndarray
        The pair's connections (:data:`jobs.report.catalog.CONNECTION_FIELDS`).
    site : Path
        The report's folder.
    players : int, optional
        Splices with players: the representatives of this many families, longest first.
    seconds : float, optional
        A player's margin before the cut and after the blend.
    blend_seconds : float, optional
        The splices' blend (``wtsj splice --blend-seconds``).
    features : dict, optional
        Features of both sequences if already read.

    Returns
    -------
    FeaturedPair
    """
    params = catalog.params
    ids = (catalog.sequences[a]["id"], catalog.sequences[b]["id"])
    key = pair_key(a, b)
    folder = site / "pairs" / key
    folder.mkdir(parents=True, exist_ok=True)
    if features is None:
        features = read_features(out, list(ids), versions=params.library, runs=params.state.done_runs)
    A, B = features[ids[0]], features[ids[1]]
    intervals = np.stack([rows[k] for k in ("a_start", "a_end", "b_start", "b_end")], axis=1)
    fig = pair_figure(A, B, params.eps, params.l, intervals, ids,
                      families=rows["family"])
    fig.savefig(folder / "matrix.png", format="png")
    families = []
    for k in np.flatnonzero(rows["representative"]):
        interval = tuple(int(x) for x in intervals[k])
        path, cost = best_path(A, B, interval, params.eps)
        cut = best_cut(A, B, path)
        families.append({"family": int(rows["family"][k]), "connection": list(interval),
                         "score": int(score_and_time_scale(*interval)[0]),
                         "members": int(np.count_nonzero(rows["family"] == rows["family"][k])),
                         "cut": [int(cut[0]), int(cut[1])], "mean_distance": float(cost / len(path))})
    families.sort(key=lambda f: f["family"])
    written = ["matrix.png"]
    splices = []
    problems = []
    for family in sorted(families, key=lambda f: (-f["score"], f["family"]))[:max(players, 0)]:
        suffix = ".amc" if catalog.sequences[a]["format"] == "amc" else ".bvh"
        try:
            splice, files = _splice(out, params, ids, family["family"], folder / f"family{family['family']}_"
                                    f"{default_output(ids[0], ids[1], suffix).name}", seconds, blend_seconds)
        except UNSPLICEABLE as exc:  # a file gone or changed, two rigs: the page says why
            problems.append({"family": family["family"], "reason": str(exc)})
            continue
        splices.append(splice)
        written += files
    data = {"key": key, "a": a, "b": b, "families": families, "splices": splices, "problems": problems}
    (folder / "pair.js").write_text(f"WTSJ.featured({json.dumps(data, separators=(',', ':'))});\n")
    written.append("pair.js")
    return FeaturedPair(key, len(splices), tuple(f"pairs/{key}/{name}" for name in written),
                        tuple(p["reason"] for p in problems))


def _splice(out, params, ids, family: int, output: Path, seconds: float,
            blend_seconds: float) -> tuple[dict, list[str]]:
    result = splice_sequences(out, ids[0], ids[1], output, family=family, blend_seconds=blend_seconds, params=params)
    files = [output.name]
    if result.skeleton is not None:  # an AMC file needs its ASF beside it
        shutil.copyfile(result.skeleton, output.parent / result.skeleton.name)
        files.append(result.skeleton.name)
    motion = result.motion.positions()
    seam, blend = result.plan.file_cut[0], result.blend_frames
    frames = preview_frames(motion.n_frames, seam, blend, motion.frame_rate, seconds=seconds)
    points = np.round(motion.positions[frames], POSITION_DECIMALS)
    bones = drawn_bones(motion.positions[frames], motion.parents)
    return {
        "family": family, "file": output.name,
        "skeleton": result.skeleton.name if result.skeleton is not None else None,
        "frame_rate": float(motion.frame_rate), "n_frames": int(motion.n_frames), "seam": int(seam),
        "blend": int(blend), "up": result.up, "cut": [int(x) for x in result.plan.cut],
        "file_cut": [int(x) for x in result.plan.file_cut], "frames": frames.tolist(),
        "joints": list(motion.joint_names), "bones": [list(bone) for bone in bones],
        "positions": points.reshape(len(frames), -1).tolist(),
    }, files
