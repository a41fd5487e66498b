"""``flexarm run [MODEL] [options]``: the task through the ROS 2 nodes, recorded to a bag.

Planner, simulator and controller run in one process on one rclpy executor
(flexarm_bringup); the closed loop runs the model's task to its end plus a
settling tail, every topic is recorded to a rosbag2 bag (MCAP), and the
output directory gets the bag and summary.json. Progress lines follow the
simulated time (every 10 %, and a last line). Exit status: 0 done, 1 the run
failed (a node's error: summary.json says why; or it could not start: nothing
written), 2 bad arguments (nothing written), 130 / 143 / 129 interrupted by
SIGINT / SIGTERM / SIGHUP (summary.json with state interrupted and the bag so
far). ROS 2 (rclpy) is imported only when the command runs, so the rest of
``flexarm`` works without it.
"""
import argparse

from flexarm_model import defaults as D
from flexarm_model.cli.common import nonnegative as _nonnegative, positive as _positive
from .cli_options import add_task_arguments


def register(subparsers):
    p = subparsers.add_parser("run", help="run the task through the ROS 2 nodes (closed loop, "
                                          "bag, summary)",
                              description=__doc__.split("\n\n", 1)[1],
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    add_task_arguments(p, "results/<model>-<date-time>")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                   help="lockstep (deterministic, default) or realtime (wall-clock timer)")
    p.add_argument("--n-points", type=int, default=D.N_POINTS, metavar="N",
                   help=f"linearizations of the gain schedule (default {D.N_POINTS})")
    p.add_argument("--beta", type=_positive, default=D.BETA,
                   help=f"relative damping of the servo loops (default {D.BETA:g})")
    p.add_argument("--controller", choices=("pd", "lqr", "lqg", "servo"), default="pd",
                   help="pd (the paper's eq. 19-23, sampled, default), lqr or lqg (designed "
                        "from the linear models with the controller node's default weights), "
                        "or servo (eq. 19-23 in the sim's servo drives, evaluated inside the "
                        "integration: for pure force sources, e.g. paper_manipulator_pure); "
                        "docs/control.md")
    p.add_argument("--sensor-noise", type=_floats, metavar="POS,VEL,TIP",
                   help="std of seeded Gaussian sensor noise on every measured position "
                        "(m, rad), velocity (per s) and tip coordinate (m); default off")
    p.add_argument("--noise-seed", type=int, default=0, metavar="N",
                   help="seed of the sensor noise (default 0)")
    p.add_argument("--force-limit", type=_floats, metavar="F1,F2,...",
                   help="actuator force limits, actuator order (N, N m; inf for none)")
    p.add_argument("--disturbance", type=_floats, metavar="D1,D2,...",
                   help="initial actuator disturbance, actuator order (m, rad; default: the "
                        "model's task)")
    p.add_argument("--no-feedforward", action="store_true", help="do not apply u0")
    p.add_argument("--du-timeout", type=_positive, default=D.DU_TIMEOUT_S, metavar="S",
                   help=f"lock-step: stop with an error when du does not come (default "
                        f"{D.DU_TIMEOUT_S:g} s)")
    p.add_argument("--integrator", choices=("trbdf2", "rk4"), default=D.INTEGRATOR,
                   help="fixed-step integrator of the plant (default trbdf2, L-stable)")
    p.add_argument("--executor", choices=("single", "events"), default="events",
                   help="rclpy executor: events (rclpy's EventsExecutor, default: several "
                        "times less overhead per message, see docs/ros.md) or single "
                        "(SingleThreadedExecutor)")
    p.add_argument("--no-lean", action="store_true",
                   help="give the in-process nodes parameter services and QoS-event warnings "
                        "(slower; by default they are lean, see docs/ros.md)")
    p.add_argument("--domain", type=_domain, metavar="N",
                   help="ROS domain id of the run (default: a free one, locked for the run "
                        "so that concurrent runs never share it; printed and in summary.json)")
    p.add_argument("--namespace", metavar="NAME",
                   help="namespace of the nodes and topics (default /flexarm; any other "
                        "also moves /clock to NAME/clock)")
    p.add_argument("--no-markers", action="store_true",
                   help="the sim publishes no visualization markers (the animation is then drawn "
                        "from joint_states)")
    p.add_argument("--marker-rate", type=_positive, default=D.MARKER_RATE_HZ, metavar="HZ",
                   help=f"marker rate in simulated time, <= --rate (default "
                        f"{D.MARKER_RATE_HZ:g} Hz)")
    p.add_argument("--deflection-scale", type=_nonnegative, default=D.DEFLECTION_SCALE,
                   metavar="X",
                   help="draw the flexible deformations X times exaggerated in the markers and "
                        "the animation (default 1: true size)")
    p.add_argument("--no-animation", action="store_true",
                   help="do not write animation.gif (see 'flexarm animate')")
    p.add_argument("--start-timeout", type=_positive, default=D.START_TIMEOUT_S, metavar="S",
                   help=f"longest wait for the nodes to be ready (default "
                        f"{D.START_TIMEOUT_S:g} s)")
    p.set_defaults(func=run)


def run(args):
    from flexarm_model.cli import CommandError
    if args.n_points < 1:
        raise CommandError(f"--n-points must be >= 1, got {args.n_points}")
    if args.marker_rate > args.rate:
        raise CommandError(f"--marker-rate must be <= the control rate --rate = {args.rate:g} "
                           f"Hz, got {args.marker_rate:g}")
    try:
        from . import run as bringup
    except ImportError as exc:
        raise CommandError(f"flexarm run needs ROS 2 (rclpy) and the flexarm node packages: "
                           f"{exc}") from None
    return bringup.main_from_args(args)


def _domain(text):
    try:
        d = int(text)
    except ValueError:
        d = -1
    if not 0 <= d <= 232:
        raise argparse.ArgumentTypeError(f"{text!r} is not a ROS domain id (0..232)")
    return d


def _floats(text):
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of "
                                         f"numbers") from None
