"""The options ``flexarm run`` and ``flexarm study`` share (defaults: flexarm_model.defaults)."""
from flexarm_model import defaults as D
from flexarm_model.cli.common import nonnegative, positive


def add_task_arguments(p, out_default):
    """MODEL, --out (default ``out_default``), --rate, --tail, --duration, --t-acc, --quiet."""
    p.add_argument("model", nargs="?", default="paper_manipulator", metavar="MODEL",
                   help="built-in model name or YAML path (default paper_manipulator)")
    p.add_argument("--out", metavar="DIR", help=f"output directory (default {out_default})")
    p.add_argument("--rate", type=positive, default=D.RATE_HZ, metavar="HZ",
                   help=f"control rate (default {D.RATE_HZ:g} Hz)")
    p.add_argument("--tail", type=nonnegative, default=D.TAIL_S, metavar="S",
                   help=f"settling time simulated after the motion (default {D.TAIL_S:g} s)")
    p.add_argument("--duration", type=positive, metavar="S",
                   help="motion time (default: the model's task)")
    p.add_argument("--t-acc", type=positive, metavar="S",
                   help="acceleration time (default: the model's task)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
