"""Synthetic mocap libraries with planted connections, cut from real CMU feature sequences.

A benchmark tool, not part of the product: it makes libraries whose true connections are known.

Every synthetic sequence is a splice of *segments* of real feature sequences (the ``(n, 30)``
float32 matrices of :func:`wtsj_core.mocap.load_features`). Each segment is time-warped by its own
factor in ``warp`` (0.7-1.3; linear-interpolation resampling, so a segment of ``L`` source frames
becomes ``round(L * factor)`` frames), and every sequence gets its own small Gaussian jitter
(``noise``, clipped back into ``[0, 1]``). Lengths are uniform in ``[min_len, max_len]``. The
library is written as ``DIR/syn_XXXX.npy`` (float32, read by :mod:`jobs.pipeline.ingest`), plus
``DIR/planted.csv`` (the planted connections) and ``DIR/segments.csv`` (provenance of every frame).

The relatedness problem, and how it is solved
---------------------------------------------
The shared source library is small: 24 sequences, 67,672 frames. A 1,000-sequence library of
~1,750 frames each (1.75 M frames) cut from it at random reuses every source frame ~26 times, so a
random pair of synthetic sequences often holds copies of the same source material; and real
motion repeats itself besides (walk cycles, standing still): joining 77 random 1,500-frame chunks
of *different* source material (eps 0.25, l 60) connects 6 of them (8 %). Measured without the
isolation below (``isolate=False``, N = 100, seed 0): 1,095 of the 4,950 pairs share >= 60 source
frames, and of the other pairs 103 of a sample of 300 (34 %) are connectable all the same: about
half of all pairs connect. "Unrelated pairs" would vanish and the pruning benchmark would measure
nothing. Disjoint source slices per group do not
solve it: there are not enough frames (67k / 333 groups = 200 frames each), and the natural
repetition connects disjoint slices anyway.

So sequences come in **families** of 2-4 (``family_size``), and relatedness is made explicit:

* Every member of a family holds the family's *shared* segment (source frames ``shared_len``,
  120-400, so that even warped by 0.7 a copy has >= 84 frames, more than l = 60); families of 3+
  also plant a second shared segment in two of their members. The rest of each sequence is
  *filler*: random segments of the whole source library (``filler_len`` source frames each).
* Every family gets one fixed random **symmetry of the unit cube** ``T_f(x)_k = x_perm[k]`` or
  ``1 - x_perm[k]`` (a permutation of the 30 features composed with a reflection of a random
  subset), applied to all of its members' frames. ``T_f`` is an isometry mapping ``[0, 1]^30``
  onto itself: inside a family every distance, and so every matching matrix and connection, is
  exactly what it would be without the transform; values stay in ``[0, 1]``; the sequence keeps
  the smoothness, speed and distance statistics of real features (it is a plausible feature
  sequence for the join, though it is no longer the feature vector of a physically posed body).
  Across families the features no longer line up: the feature means differ (0.13 to 0.84) so a
  permuted or reflected frame lands ~1.0 away from any real one. Transforms are drawn with a
  guard: a candidate is redrawn if, on a fixed probe sample of source frames, it maps some frame
  within ``separation`` (0.5 = 2 x the default eps) of that frame's image under the transform
  of a family drawn already; that is the case that matters, the same source frame reused by two
  families. Measured (seed 0, eps 0.25, l 60, delta 0.1, sampled pairs joined exactly with
  ``l_eps_join``): no unrelated pair connectable at N = 100 (0 of 300 sampled) or N = 1000 (0 of
  400), versus 34 % without the transforms (above); recall of the planted connections 164 / 164
  at N = 100 and 1,689 / 1,691 at N = 1000 (the two misses have an interval shorter than l;
  every planted row with both intervals >= l frames is found).
* ``planted.csv`` lists, for every pair of sequences of the *same family* (``seq_a < seq_b``),
  every pair of their segments that copy the same source sequence with an overlap of at least
  ``min_overlap`` (60) source frames: the planted shared segments (``kind = shared``) and chance
  overlaps of fillers (``kind = incidental``), with the synthetic frame intervals (0-based,
  inclusive) where the common source frames sit in each. Cross-family reuse of source frames is
  not a connection: the transforms differ. "Unrelated" = not a pair of ``planted.csv`` = members
  of different families.
Two modes, and what each models:

* **natural** (``isolate=False``, the default): no transforms. A library of real motion as a
  large capture library is: the same kinds of movement recur across unrelated takes (walk
  cycles, standing), so many pairs outside the planted families connect, and every pair with
  overlapping source frames is planted, across families too. This is the case the job must be
  fast on.
* **isolated** (``isolate=True``, ``--isolate``): the per-family transforms above. Unrelated
  families are about 1.0 apart, so pruning removes nearly every unrelated pair. It measures
  recall of planted connections cleanly, but it is a best case for pruning, not a real library.

The figures above come from :func:`measure_library`, which the CLI prints::

    python -m benchmarks.synthetic --source ../shared/data/cmu --n 100 --out DIR [--seed S] [--isolate]

Everything is deterministic for a seed (the sources are taken in sorted name order).
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from wtsj_core import resample_frames
from wtsj_core.mocap import FEATURE_DIM

if __package__ in (None, ""):  # run as a file
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

PLANTED_COLUMNS = [
    "seq_a", "seq_b", "a_start", "a_end", "b_start", "b_end",
    "source", "src_start", "src_end", "family", "kind",
]
SEGMENT_COLUMNS = ["seq_id", "family", "kind", "source", "src_start", "src_end", "start", "end", "warp"]
_PROBES = 512
_MAX_DRAWS = 200
_MIN_TAIL = 60  # a filler never leaves a tail shorter than this; the last one absorbs it


@dataclass(frozen=True)
class CubeSymmetry:
    """``x -> y`` with ``y[k] = x[perm[k]]``, then ``y[k] = 1 - y[k]`` where ``flip[k]``."""

    perm: np.ndarray
    flip: np.ndarray

    @classmethod
    def identity(cls, dim: int = FEATURE_DIM) -> "CubeSymmetry":
        return cls(np.arange(dim), np.zeros(dim, dtype=bool))

    @classmethod
    def random(cls, rng: np.random.Generator, dim: int = FEATURE_DIM) -> "CubeSymmetry":
        return cls(rng.permutation(dim), rng.random(dim) < 0.5)

    def apply(self, x: np.ndarray) -> np.ndarray:
        """Transform the rows of ``x`` (any leading shape, last axis the features)."""
        y = x[..., self.perm]
        return np.where(self.flip, 1.0 - y, y).astype(x.dtype, copy=False)


@dataclass
class _Segment:
    seq: int
    family: int
    kind: str  # "shared" (planted on purpose) or "filler"
    shared_id: int  # family-local id of a shared segment, -1 for fillers
    source: str
    src_start: int
    src_len: int
    out_len: int
    start: int = 0  # position in the synthetic sequence, set when the sequence is assembled

    @property
    def warp(self) -> float:
        return self.out_len / self.src_len

    def frames_of(self, lo: int, hi: int) -> tuple[int, int]:
        """Synthetic frames (inclusive) whose resampling position lies in source frames lo..hi."""
        scale = (self.out_len - 1) / max(self.src_len - 1, 1)
        k0 = int(np.ceil((lo - self.src_start) * scale - 1e-9))
        k1 = int(np.floor((hi - self.src_start) * scale + 1e-9))
        k0, k1 = max(k0, 0), min(k1, self.out_len - 1)
        return self.start + k0, self.start + k1


def _check_sources(sources: dict) -> dict[str, np.ndarray]:
    if not sources:
        raise ValueError("no source sequences given")
    out = {}
    for name in sorted(sources):
        arr = np.asarray(sources[name], dtype=np.float32)
        if arr.ndim != 2 or arr.shape[1] != FEATURE_DIM or len(arr) < 2:
            raise ValueError(f"source {name!r}: expected an (n >= 2, {FEATURE_DIM}) matrix, got {arr.shape}")
        if not np.isfinite(arr).all() or arr.min() < 0 or arr.max() > 1:
            raise ValueError(f"source {name!r}: features must be finite and in [0, 1]")
        out[name] = arr
    return out


def family_sizes(n: int, rng: np.random.Generator, lo: int = 2, hi: int = 4) -> list[int]:
    """Split ``n`` sequences into families of ``lo``..``hi`` members (one family if ``n < lo``)."""
    sizes, rem = [], n
    while rem > 0:
        s = min(rem, int(rng.integers(lo, hi + 1)))
        if 0 < rem - s < lo:  # never leave a remainder that cannot form a family
            s = rem if rem <= hi else rem - lo
        sizes.append(s)
        rem -= s
    return sizes


def draw_transforms(count: int, sources: dict[str, np.ndarray], rng: np.random.Generator,
                    separation: float = 0.5) -> list[CubeSymmetry]:
    """Draw ``count`` cube symmetries that keep every probe frame ``separation`` apart pairwise.

    A candidate is redrawn while some probe frame (a fixed random sample of source frames) lands
    within ``separation`` of its image under a transform already chosen; after ``_MAX_DRAWS``
    tries the best candidate (largest minimum) is kept.
    """
    frames = np.concatenate(list(sources.values()))
    probes = frames[rng.integers(0, len(frames), min(_PROBES, len(frames)))].astype(np.float64)
    chosen, images = [], np.empty((0,) + probes.shape)
    for _ in range(count):
        best, best_gap = None, -1.0
        for _ in range(_MAX_DRAWS):
            cand = CubeSymmetry.random(rng, probes.shape[1])
            img = cand.apply(probes)
            gap = np.sqrt(((images - img) ** 2).sum(axis=2).min()) if len(images) else np.inf
            if gap > best_gap:
                best, best_gap, best_img = cand, gap, img
            if gap >= separation:
                break
        chosen.append(best)
        images = np.concatenate([images, best_img[None]])
    return chosen


def _pick_source(rng, names, lengths, min_len: int) -> str:
    ok = lengths >= min_len
    if not ok.any():
        ok = lengths == lengths.max()
    weights = np.where(ok, lengths, 0).astype(np.float64)
    return names[int(rng.choice(len(names), p=weights / weights.sum()))]


def _resample(src: np.ndarray, start: int, src_len: int, out_len: int) -> np.ndarray:
    return resample_frames(src, start + np.linspace(0.0, src_len - 1, out_len))


def plan_library(sources: dict[str, np.ndarray], n: int, *, min_len=500, max_len=3000, seed=0,
                 warp=(0.7, 1.3), shared_len=(120, 400), filler_len=(100, 500),
                 family_size=(2, 4)) -> tuple[list[list[_Segment]], list[int]]:
    """Decide every segment of every sequence (no frames yet); returns (segments per seq, family)."""
    rng = np.random.default_rng([seed, 0])
    names = list(sources)
    lengths = np.array([len(sources[s]) for s in names])
    w_lo, w_hi = warp
    seqs: list[list[_Segment]] = []
    family_of: list[int] = []
    for fam, size in enumerate(family_sizes(n, rng, *family_size)):
        members = list(range(len(seqs), len(seqs) + size))
        targets = rng.integers(min_len, max_len + 1, size)
        budget = int(0.35 * targets.min() / w_hi)  # two shared copies take <= 70 % of a sequence
        lo = shared_len[0]
        if budget < lo and size > 1:
            raise ValueError(f"min_len {min_len} too small for shared segments of {lo} source frames "
                             f"(need min_len >= {int(np.ceil(lo * w_hi / 0.35))})")
        hi = max(lo, min(shared_len[1], budget))
        shared_holders = [members]
        if size >= 3:
            shared_holders.append(sorted(rng.choice(members, 2, replace=False).tolist()))
        per_seq = {m: [] for m in members}
        for sid, holders in enumerate(shared_holders if size > 1 else []):
            L = int(rng.integers(lo, hi + 1))
            src = _pick_source(rng, names, lengths, L)
            L = min(L, len(sources[src]))
            s0 = int(rng.integers(0, len(sources[src]) - L + 1))
            for m in holders:
                out_len = max(1, round(L * rng.uniform(w_lo, w_hi)))
                per_seq[m].append(_Segment(m, fam, "shared", sid, src, s0, L, out_len))
        for m, target in zip(members, targets):
            segs = per_seq[m]
            rem = int(target) - sum(s.out_len for s in segs)
            while rem > 0:
                w = rng.uniform(w_lo, w_hi)
                L = int(rng.integers(filler_len[0], filler_len[1] + 1))
                out_len = round(L * w)
                if rem - out_len < _MIN_TAIL:
                    out_len, L = rem, max(2, round(rem / w))
                src = _pick_source(rng, names, lengths, L)
                L = min(L, len(sources[src]))
                s0 = int(rng.integers(0, len(sources[src]) - L + 1))
                segs.append(_Segment(m, fam, "filler", -1, src, s0, L, out_len))
                rem -= out_len
            order = rng.permutation(len(segs))
            pos = 0
            for k in order:
                segs[k].start = pos
                pos += segs[k].out_len
            seqs.append(sorted(segs, key=lambda s: s.start))
            family_of.append(fam)
    return seqs, family_of


def planted_connections(seqs: list[list[_Segment]], classes: list[int], family_of: list[int],
                        min_overlap: int = 60) -> pd.DataFrame:
    """Every pair of segments of two sequences of one transform class that copy common source frames.

    Parameters
    ----------
    seqs : list of list of _Segment
    classes : list of int
        Transform class of each sequence (its family when isolated, else 0 for all).
    family_of : list of int
    min_overlap : int
        Minimum common source frames.

    Returns
    -------
    pandas.DataFrame
        Columns ``PLANTED_COLUMNS``, sorted.
    """
    segs = [s for seq in seqs for s in seq]
    groups: dict[tuple[int, str], list[_Segment]] = {}
    for s in segs:
        groups.setdefault((classes[s.seq], s.source), []).append(s)
    rows = []
    for group in groups.values():
        group.sort(key=lambda s: s.src_start)
        for i, x in enumerate(group):
            x_end = x.src_start + x.src_len - 1
            for y in group[i + 1:]:
                if y.src_start > x_end - min_overlap + 1:
                    break
                lo, hi = y.src_start, min(x_end, y.src_start + y.src_len - 1)
                if x.seq == y.seq or hi - lo + 1 < min_overlap:
                    continue
                a, b = (x, y) if x.seq < y.seq else (y, x)
                a0, a1 = a.frames_of(lo, hi)
                b0, b1 = b.frames_of(lo, hi)
                same = family_of[a.seq] == family_of[b.seq]
                kind = "shared" if (same and a.shared_id >= 0 and a.shared_id == b.shared_id) else "incidental"
                rows.append((_name(a.seq), _name(b.seq), a0, a1, b0, b1, a.source, lo, hi,
                             family_of[a.seq] if same else -1, kind))
    df = pd.DataFrame(rows, columns=PLANTED_COLUMNS)
    for c in ("a_start", "a_end", "b_start", "b_end", "src_start", "src_end", "family"):
        df[c] = df[c].astype(np.int64)
    return df.sort_values(PLANTED_COLUMNS[:6]).reset_index(drop=True)


def _name(i: int) -> str:
    return f"syn_{i:04d}"


def make_library(sources: dict[str, np.ndarray], n: int, out_dir, *, min_len: int = 500,
                 max_len: int = 3000, seed: int = 0, noise: float = 0.01, isolate: bool = False,
                 warp=(0.7, 1.3), shared_len=(120, 400), filler_len=(100, 500),
                 family_size=(2, 4), min_overlap: int = 60, separation: float = 0.5) -> pd.DataFrame:
    """Write a synthetic library of ``n`` sequences to ``out_dir``; return its planted connections.

    Parameters
    ----------
    sources : dict of str -> numpy.ndarray
        Real ``(n_frames, 30)`` feature sequences in ``[0, 1]`` (taken in sorted name order).
    n : int
        Number of synthetic sequences (``syn_0000`` ..).
    out_dir : str or Path
        Created if missing; ``syn_XXXX.npy``, ``planted.csv`` and ``segments.csv`` are written
        (old ``syn_*.npy`` files there are removed first, so the folder is exactly this library).
    min_len, max_len : int
        Sequence lengths, uniform, inclusive.
    seed : int
        Everything is a function of ``seed`` and the sources.
    noise : float
        Standard deviation of the per-frame Gaussian jitter (then clipped into [0, 1]).
    isolate : bool
        Give each family its own cube-symmetry transform (see the module docstring). Off by
        default: the natural library, where unrelated sequences meet as real motion does.
    warp, shared_len, filler_len, family_size : (lo, hi)
        Time-warp factors; source frames of shared and filler segments; family sizes.
    min_overlap : int
        Minimum common source frames for a planted connection.
    separation : float
        Probe-frame separation the transforms of different families keep.

    Returns
    -------
    pandas.DataFrame
        The rows of ``planted.csv``: ``seq_a < seq_b``, the 0-based inclusive intervals
        ``a_start..a_end`` / ``b_start..b_end``, the common ``source`` frames, family and kind.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    if not 1 <= min_len <= max_len:
        raise ValueError(f"need 1 <= min_len <= max_len, got {min_len}, {max_len}")
    if not 0 < warp[0] <= warp[1]:
        raise ValueError(f"warp factors must be positive, got {warp}")
    sources = _check_sources(sources)
    seqs, family_of = plan_library(sources, n, min_len=min_len, max_len=max_len, seed=seed, warp=warp,
                                   shared_len=shared_len, filler_len=filler_len, family_size=family_size)
    n_fam = max(family_of) + 1
    t_rng = np.random.default_rng([seed, 1])
    transforms = (draw_transforms(n_fam, sources, t_rng, separation) if isolate
                  else [CubeSymmetry.identity()] * n_fam)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("syn_*.npy"):
        old.unlink()
    seg_rows = []
    for i, segs in enumerate(seqs):
        noise_rng = np.random.default_rng([seed, 2, i])
        parts = [_resample(sources[s.source], s.src_start, s.src_len, s.out_len) for s in segs]
        x = transforms[family_of[i]].apply(np.concatenate(parts))
        if noise > 0:
            x = x + noise_rng.normal(0.0, noise, x.shape)
        x = np.clip(x, 0.0, 1.0).astype(np.float32)
        np.save(out / f"{_name(i)}.npy", x)
        seg_rows += [(_name(i), s.family, s.kind, s.source, s.src_start, s.src_start + s.src_len - 1,
                      s.start, s.start + s.out_len - 1, round(s.warp, 4)) for s in segs]
    classes = family_of if isolate else [0] * n
    planted = planted_connections(seqs, classes, family_of, min_overlap)
    planted.to_csv(out / "planted.csv", index=False)
    pd.DataFrame(seg_rows, columns=SEGMENT_COLUMNS).to_csv(out / "segments.csv", index=False)
    return planted


def load_sources(source_dir) -> dict[str, np.ndarray]:
    """Features of every motion file of a library folder (:func:`wtsj_core.mocap.iter_library`)."""
    from wtsj_core.mocap import iter_library, load_features

    sources = {seq_id: load_features(path) for seq_id, path in iter_library(source_dir)}
    if not sources:
        raise ValueError(f"no motion files under {source_dir}")
    return sources


def read_library(out_dir) -> tuple[dict[str, np.ndarray], pd.DataFrame]:
    """Read back a synthetic library: ``({seq_id: features}, planted)``."""
    out = Path(out_dir)
    feats = {p.stem: np.load(p) for p in sorted(out.glob("syn_*.npy"))}
    return feats, pd.read_csv(out / "planted.csv")


def _overlaps(c, row) -> bool:
    return (c.p_start <= row.a_end and row.a_start <= c.p_end
            and c.q_start <= row.b_end and row.b_start <= c.q_end)


def measure_library(features: dict[str, np.ndarray], planted: pd.DataFrame, *, eps: float = 0.25,
                    l: int = 60, delta: float = 0.1, sample: int = 300, seed: int = 0) -> dict:
    """Join planted pairs and a sample of unrelated pairs with ``wtsj_core.l_eps_join``.

    A planted row is *recalled* when one connection of its pair overlaps both of its intervals.
    ``joinable`` rows are those whose intervals both have at least ``l`` frames (shorter ones
    cannot hold an l-connection of their own; they count in ``planted`` but not in
    ``joinable``). Unrelated pairs are pairs not in ``planted``; ``sample`` of them (uniformly,
    all if fewer) are joined, and the connectable fraction reported.

    Returns
    -------
    dict
        ``planted``, ``recalled``, ``joinable``, ``joinable_recalled``, ``planted_pairs``,
        ``unrelated_pairs``, ``unrelated_sampled``, ``unrelated_connectable``,
        ``unrelated_connectable_pairs`` (list), ``missed`` (DataFrame of unrecalled rows),
        ``seconds``.
    """
    from wtsj_core import l_eps_join

    started = time.perf_counter()
    ids = sorted(features)
    pairs_planted = set(zip(planted.seq_a, planted.seq_b))
    found = {p: l_eps_join(features[p[0]], features[p[1]], eps, l, delta=delta) for p in sorted(pairs_planted)}
    hit = np.array([any(_overlaps(c, r) for c in found[(r.seq_a, r.seq_b)])
                    for r in planted.itertuples()], dtype=bool)
    joinable = ((planted.a_end - planted.a_start + 1 >= l) & (planted.b_end - planted.b_start + 1 >= l)).to_numpy()
    rng = np.random.default_rng([seed, 3])
    n = len(ids)
    total = n * (n - 1) // 2
    unrelated_total = total - len(pairs_planted)
    chosen: set[tuple[str, str]] = set()
    if unrelated_total <= sample:
        chosen = {(a, b) for i, a in enumerate(ids) for b in ids[i + 1:] if (a, b) not in pairs_planted}
    else:
        while len(chosen) < sample:
            i, j = sorted(rng.choice(n, 2, replace=False))
            if (ids[i], ids[j]) not in pairs_planted:
                chosen.add((ids[i], ids[j]))
    connectable = [p for p in sorted(chosen) if l_eps_join(features[p[0]], features[p[1]], eps, l, delta=delta)]
    return {
        "planted": len(planted), "recalled": int(hit.sum()),
        "joinable": int(joinable.sum()), "joinable_recalled": int((hit & joinable).sum()),
        "planted_pairs": len(pairs_planted), "unrelated_pairs": unrelated_total,
        "unrelated_sampled": len(chosen), "unrelated_connectable": len(connectable),
        "unrelated_connectable_pairs": connectable, "missed": planted[~hit],
        "seconds": time.perf_counter() - started,
    }


def report_lines(m: dict) -> list[str]:
    """Human-readable lines of :func:`measure_library`'s figures."""
    pct = lambda a, b: f"{100.0 * a / b:.1f} %" if b else "n/a"  # noqa: E731
    return [
        f"planted connections: {m['planted']} in {m['planted_pairs']} pairs; recalled by l_eps_join: "
        f"{m['recalled']} ({pct(m['recalled'], m['planted'])}); of the {m['joinable']} with both "
        f"intervals >= l: {m['joinable_recalled']} ({pct(m['joinable_recalled'], m['joinable'])})",
        f"unrelated pairs: {m['unrelated_pairs']}; sampled {m['unrelated_sampled']}, connectable "
        f"{m['unrelated_connectable']} ({pct(m['unrelated_connectable'], m['unrelated_sampled'])})",
        f"measured in {m['seconds']:.1f} s",
    ]


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks.synthetic --source DIR --n N --out DIR [--seed S]``."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.synthetic", description=__doc__.split("\n")[0])
    parser.add_argument("--source", type=Path, required=True, help="real mocap library (e.g. ../shared/data/cmu)")
    parser.add_argument("--n", type=int, required=True, help="number of synthetic sequences")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--min-len", type=int, default=500)
    parser.add_argument("--max-len", type=int, default=3000)
    parser.add_argument("--noise", type=float, default=0.01)
    parser.add_argument("--isolate", action="store_true",
                        help="per-family cube symmetries: unrelated families about 1.0 apart (a best case)")
    parser.add_argument("--sample", type=int, default=300, help="unrelated pairs to join for the check (0: skip)")
    parser.add_argument("--eps", type=float, default=0.25)
    parser.add_argument("-l", type=int, default=60)
    parser.add_argument("--delta", type=float, default=0.1)
    args = parser.parse_args(argv)
    try:
        t0 = time.perf_counter()
        sources = load_sources(args.source)
        t1 = time.perf_counter()
        planted = make_library(sources, args.n, args.out, min_len=args.min_len, max_len=args.max_len,
                               seed=args.seed, noise=args.noise, isolate=args.isolate)
        t2 = time.perf_counter()
    except (ValueError, OSError) as exc:
        print(f"synthetic: {exc}", file=sys.stderr)
        return 1
    frames = sum(len(np.load(p, mmap_mode="r")) for p in args.out.glob("syn_*.npy"))
    print(f"sources: {len(sources)} sequences, {sum(map(len, sources.values()))} frames ({t1 - t0:.1f} s)")
    print(f"wrote {args.n} sequences, {frames} frames, {len(planted)} planted connections to {args.out} "
          f"({t2 - t1:.1f} s)")
    if args.sample > 0:
        features, planted = read_library(args.out)
        m = measure_library(features, planted, eps=args.eps, l=args.l, delta=args.delta,
                            sample=args.sample, seed=args.seed)
        print("\n".join(report_lines(m)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
