"""``flexarm record [TOPIC ...] [--out BAG]``: record running flexarm nodes into an MCAP bag.

The recorder node of flexarm_bringup (``ros2 run flexarm_bringup recorder_node``) in
this process: it records the flexarm topics (or the absolute TOPICs given) of nodes
started separately, with the types the ROS graph reports, into a rosbag2 MCAP bag,
until Ctrl-C or SIGTERM, then closes the bag and prints the count per topic. No
``ros2 bag`` needed. ROS 2 (rclpy) is imported only when the command runs.
"""
import argparse


def register(subparsers):
    p = subparsers.add_parser("record", help="record the flexarm topics of running nodes into "
                                             "an MCAP bag (until Ctrl-C / SIGTERM)",
                              description=__doc__.split("\n\n", 1)[1],
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("topics", nargs="*", metavar="TOPIC",
                   help="absolute topic names (default: every flexarm topic)")
    p.add_argument("--out", "-o", metavar="BAG",
                   help="bag directory to create (default flexarm-<date-time>)")
    p.set_defaults(func=run)


def run(args):
    from flexarm_model.cli import CommandError
    for t in args.topics:
        if not t.startswith("/"):
            raise CommandError(f"topic {t!r} is not an absolute name (start it with /)")
    try:
        from . import recorder_node as node
    except ImportError as exc:
        raise CommandError(f"flexarm record needs ROS 2 (rclpy) and flexarm_bringup: "
                           f"{exc}") from None
    return node.main_from_args(args)
