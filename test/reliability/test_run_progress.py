"""Issue 9, item 1: the progress of ``flexarm run`` follows SIMULATED time.

Before, a progress line was printed by a 1 s wall-clock timer, so a loop shorter than 1 s
printed none and a slow machine printed many: the README's test of the paper run failed on
a quiet machine. Now there is a line at every 10 % of the simulated duration (the first
/clock stamp at or after each mark) and a last line with the final state: the same lines
on any machine. On the code before the fix this test fails: the 0.3 s flex2 loop takes
about 0.2 s of wall time, so the timer never fired and no ``t = ...`` line was printed
(and on a slow machine the count would differ anyway).
"""
import math
import re

import pytest

pytest.importorskip("rclpy")

pytestmark = [pytest.mark.ros, pytest.mark.slow]

LINE = re.compile(r"^  t = (\d+\.\d{3}) / (\d+\.\d{3}) s \((\d+) %\), real-time factor \S+"
                  r"(; (\w+))?$")


def test_progress_lines_follow_simulated_time(flexarm_run, flex2, tmp_path):
    # flex2: 0.102 s plan (51 periods + the rest point) + 0.2 s tail, at 500 Hz
    p = flexarm_run(["run", flex2, "--out", tmp_path / "out", "--tail", "0.2"])
    rc = p.wait(timeout=240)
    assert rc == 0, p.text()
    lines = [m for m in (LINE.match(s) for s in p.stdout.splitlines()) if m]
    t_end = 0.302
    dt = 0.002
    # one line at the first step at or after k/10 of the simulated time, k = 1..9 ...
    expected = [math.ceil(round(k * t_end / 10 / dt, 9)) * dt for k in range(1, 10)]
    assert len(lines) == 10, p.stdout
    for m, t in zip(lines[:9], expected):
        assert float(m.group(1)) == pytest.approx(t, abs=1e-9), m.group(0)
        assert float(m.group(2)) == pytest.approx(t_end)
        assert m.group(5) is None
    # ... and a last one, at the end, with the state
    last = lines[-1]
    assert float(last.group(1)) == pytest.approx(t_end) and last.group(3) == "100"
    assert last.group(5) == "done"
