"""``wtsj splice``: write a playable motion that plays A, then continues with B where they match."""
from __future__ import annotations

import argparse
from pathlib import Path

from jobs.cli.errors import failures, report_failure
from jobs.cli.options import add_results_options


def add_splice_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``wtsj splice`` options to a (sub)parser; its handler is :func:`run_splice`.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The ``splice`` subcommand's parser.

    Returns
    -------
    None
    """
    parser.add_argument("a", metavar="A", help="sequence that plays first")
    parser.add_argument("b", metavar="B", help="sequence it continues with")
    add_results_options(parser)
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--family", type=int, metavar="N",
                       help="splice at the representative of transition family N (default: the best family)")
    which.add_argument("--connection", type=int, metavar="N", help="splice at connection N (see --list)")
    which.add_argument("--list", action="store_true", help="list the pair's connections with their numbers and exit")
    parser.add_argument("-o", "--output", type=Path, metavar="FILE",
                        help="motion to write: FILE.bvh for BVH sources, FILE.amc for ASF/AMC sources "
                             "(default A_to_B.bvh or .amc in the working folder)")
    blend = parser.add_mutually_exclusive_group()
    blend.add_argument("--blend-frames", type=int, metavar="N", help="frames after the cut to blend over (0: hard cut)")
    blend.add_argument("--blend-seconds", type=float, metavar="S",
                       help="seconds to blend over (default: config splice.blend_seconds)")
    parser.add_argument("--fixed-blend", action="store_true",
                        help="blend over exactly that long; by default a large offset at the cut lengthens the blend "
                             "so that no joint fades faster than the recordings' 99th-percentile joint speed")
    parser.add_argument("--up", choices=("auto", "y", "z"),
                        help="the files' up axis (default: each sequence's, as it was ingested)")
    parser.add_argument("--joint-map", type=Path, metavar="FILE",
                        help="TOML of body point = \"joint name\" (default: each sequence's, as it was ingested)")
    parser.add_argument("--preview", type=Path, metavar="FILE.gif", help="also draw the seam as a stick-figure GIF")
    parser.set_defaults(handler=run_splice)


def run_splice(args) -> int:
    """Run ``wtsj splice``; print what was written (or the pair's connections) and return the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed :func:`add_splice_arguments` options.

    Returns
    -------
    int
        0 on success, 1 if nothing could be written.
    """
    from jobs.runtime.config import ConfigError, load_config, read_joint_map
    from jobs.serving.splice import pair_rows, splice_sequences
    from jobs.serving.text_table import format_table
    from wtsj_core.mocap.frame_rate import same_rate

    try:
        config = load_config(args.config)
        out = args.out if args.out is not None else config.out
        if args.blend_frames is not None and args.blend_frames < 0:
            raise ValueError(f"--blend-frames must be >= 0, got {args.blend_frames}")
        if args.blend_seconds is not None and not 0 <= args.blend_seconds < float("inf"):
            raise ValueError(f"--blend-seconds must be >= 0, got {args.blend_seconds}")
        if args.preview is not None and args.preview.suffix.lower() != ".gif":
            raise ValueError(f"{args.preview.name}: the preview must be a .gif file")
        if args.list:
            from jobs.results import resolve_run, resolve_sequence_id

            params = resolve_run(out, args.eps, args.l, args.delta)
            a, b = (resolve_sequence_id(out, name, params) for name in (args.a, args.b))
            rows = pair_rows(out, a, b, params)
            print(f"{a} x {b}: {len(rows)} connection(s), {rows.family.nunique()} family(ies) "
                  f"({params.label()}, library frames)")
            print(format_table(["number", "family", "rep", "a_start", "a_end", "b_start", "b_end", "score", "time_scale"],
                               [[r.number, r.family, "*" if r.representative else "", r.a_start, r.a_end, r.b_start,
                                 r.b_end, r.score, f"{r.time_scale:.3f}"] for r in rows.itertuples()], align="right"))
            return 0
        joint_map = read_joint_map(args.joint_map) if args.joint_map is not None else None
        result = splice_sequences(  # up axis and joint map: each sequence's ingest settings unless given
            out, args.a, args.b, args.output,
            family=args.family, number=args.connection, blend_frames=args.blend_frames, fixed_blend=args.fixed_blend,
            blend_seconds=config.splice.blend_seconds if args.blend_seconds is None else args.blend_seconds,
            joint_map=joint_map, up=args.up, eps=args.eps, l=args.l, delta=args.delta)
        if args.preview is not None:
            from jobs.serving.preview import write_splice_preview

            write_splice_preview(result.motion.positions(), result.plan.file_cut[0], result.blend_frames,
                                 args.preview, up=result.up, names=(args.a, args.b))
    except (ConfigError, *failures()) as exc:
        return report_failure(exc)
    plan = result.plan
    skeleton = f" (for skeleton {result.skeleton})" if result.skeleton is not None else ""
    print(f"wrote {result.output}{skeleton}: {result.frames} frames at {result.frame_rate:g} fps")
    if not same_rate(result.b_frame_rate, result.frame_rate):
        print(f"  {plan.b} resampled from {result.b_frame_rate:g} to {result.frame_rate:g} fps")
    longer = (f" (lengthened from {result.blend_asked}: a large offset at the cut)"
              if result.blend_frames > result.blend_asked else "")
    print(f"  {plan.a} frames 0-{plan.file_cut[0]}, then {plan.b} from frame {plan.file_cut[1] + 1} on, "
          f"blended over {result.blend_frames} frames{longer}")
    up = "--up" if args.up is not None else "ingest setting " + " / ".join(sorted({s.up for s in result.settings}))
    joints = "--joint-map" if args.joint_map is not None else "as ingested"
    points = len(result.settings[0].joint_map)
    print(f"  up axis {result.up.upper()} ({up}); joint map {joints}: {points} body point(s)")
    print(f"  connection {plan.number} (family {plan.family}): {plan.a}[{plan.connection[0]}:{plan.connection[1]}] ~ "
          f"{plan.b}[{plan.connection[2]}:{plan.connection[3]}], cut at library frames {plan.cut[0]}, {plan.cut[1]}")
    if args.preview is not None:
        print(f"wrote {args.preview}")
    return 0
