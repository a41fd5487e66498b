"""Where a cold compile of the kernels spends its time, from numba's event API.

Used by bench_model.py (``compile``) and bench_cold_start.py inside the child process
that compiles: :func:`install` before the first kernel is compiled, :func:`summary` after.
``numba:compile`` events nest (a kernel's callees are compiled while it is typed), so each
(kernel, signature) gets its inclusive CPU time and its own (exclusive) time, the
inclusive time minus that of the compiles nested in it; the exclusive times add up to the
total. A kernel's own time is mostly LLVM optimising and emitting its library, which
holds a copy of its whole callee tree (see flexarm_model/kernels/codes.py).
CPU time (time.process_time), not wall time: the machine is shared.
"""
import time
from collections import defaultdict

from numba.core import event

_stack = []                                      # [key, start, nested]
_sig = defaultdict(lambda: [0.0, 0.0, 0])        # key -> [exclusive, inclusive, compiles]


class _Listener(event.Listener):
    def on_start(self, ev):
        disp = ev.data["dispatcher"]
        f = disp.py_func
        name = f"{f.__module__}.{f.__qualname__}"
        _stack.append([(name, str(ev.data["args"])), time.process_time(), 0.0])

    def on_end(self, ev):
        key, t0, nested = _stack.pop()
        dt = time.process_time() - t0
        row = _sig[key]
        row[0] += dt - nested
        row[1] += dt
        row[2] += 1
        if _stack:
            _stack[-1][2] += dt


def install():
    """Start recording every numba compile of this process (idempotent)."""
    if not getattr(install, "_done", False):
        event.register("numba:compile", _Listener())
        install._done = True


def summary(top=12):
    """Total compile CPU time, the number of (function, signature) compiled, and the largest
    contributors by own time, plus the same summed per function (all its signatures)."""
    rows = sorted(_sig.items(), key=lambda kv: -kv[1][0])
    per_fn = defaultdict(lambda: [0.0, 0])
    for (name, _), (excl, _, n) in rows:
        per_fn[name][0] += excl
        per_fn[name][1] += n
    flexarm = [(k, v) for k, v in rows if k[0].startswith("flexarm_model.")]
    return {
        "total_cpu_s": sum(v[0] for _, v in rows),
        "signatures_compiled": len(rows),
        "flexarm_signatures_compiled": len(flexarm),
        "flexarm_cpu_s": sum(v[0] for _, v in flexarm),
        "largest": [{"function": k[0], "own_cpu_s": round(v[0], 3),
                     "inclusive_cpu_s": round(v[1], 3), "signature": k[1][:300]}
                    for k, v in rows[:top]],
        "per_function_largest": [{"function": k, "own_cpu_s": round(v[0], 3), "signatures": v[1]}
                                 for k, v in sorted(per_fn.items(), key=lambda kv: -kv[1][0])[:top]],
    }
