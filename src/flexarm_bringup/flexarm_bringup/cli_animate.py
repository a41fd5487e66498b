"""``flexarm animate BAG_OR_RUN_DIR [--out FILE.gif]``: the animation of a recorded run.

Draws the deformed arm from the side (x-z) and from above (x-y), with the tip path
so far, the nominal rigid-link arm and the time, from the bag's ``markers`` topic
(visualization_msgs/MarkerArray: what RViz and Foxglove show) or, for a bag without
markers, from ``joint_states`` with the model (--model, default the model named in
sim_status). Writes a GIF (default ``animation.gif`` in a run directory,
``<bag>-animation.gif`` beside a bare bag) and an mp4 beside it where ffmpeg is
installed. Needs rosbags and matplotlib, not ROS.
"""
import argparse

from flexarm_model.cli.common import positive as _positive


def register(subparsers):
    p = subparsers.add_parser("animate", help="animation (GIF, mp4 with ffmpeg) of a recorded "
                                              "run from its bag",
                              description=__doc__.split("\n\n", 1)[1],
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("source", metavar="BAG_OR_RUN_DIR",
                   help="a rosbag2 directory or a 'flexarm run' output directory")
    p.add_argument("--out", metavar="FILE", help="GIF to write (name ends in .gif)")
    p.add_argument("--fps", type=_positive, default=15.0, help="frames per second (default 15)")
    p.add_argument("--max-frames", type=int, default=60, metavar="N",
                   help="most frames, evenly picked (default 60)")
    p.add_argument("--model", help="model of a bag without markers (default: from sim_status)")
    p.add_argument("--no-mp4", action="store_true", help="no mp4 even where ffmpeg exists")
    p.set_defaults(func=run)


def run(args):
    from flexarm_model.cli import CommandError
    if args.max_frames < 1:
        raise CommandError(f"--max-frames must be >= 1, got {args.max_frames}")
    try:
        from . import animate as mod
    except ImportError as exc:
        raise CommandError(f"flexarm animate needs flexarm_bringup (rosbags, matplotlib): "
                           f"{exc}") from None
    res = mod.animate(args.source, out=args.out, fps=args.fps, max_frames=args.max_frames,
                      model=args.model, mp4=not args.no_mp4, say=print)
    return 0 if res.get("animation") else 1
