"""Issue 9, item 4: every input is checked before anything is written; OUT is staged.

A refused run prints one line (``flexarm: error: ...``, status 2) and leaves nothing:
before the fix the bag was opened first, so a mistyped model name, a ``--force-limit`` of
the wrong length or a model without a task left ``OUT/bag/`` without summary.json, and an
``--out`` that was an existing results directory or file gave a FileExistsError
traceback. A run that does start writes into ``<OUT>.incomplete-*`` beside OUT and moves
it into place only when summary.json is written.
"""
import json

import pytest

pytest.importorskip("rclpy")

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _refused(p, *words):
    rc = p.wait(timeout=120)
    errors = [line for line in p.stderr.splitlines() if line.startswith("flexarm")]
    assert rc == 2 and len(errors) == 1, p.text()
    assert errors[0].startswith("flexarm: error: ")
    for w in words:
        assert w in errors[0], errors[0]
    assert "Traceback" not in p.text()
    return errors[0]


@pytest.mark.parametrize("args, words", [
    (["paper_manipulatr"], ["paper_manipulatr"]),
    (["paper_manipulator", "--force-limit", "1,2"], ["--force-limit", "expected 3"]),
    (["paper_manipulator", "--disturbance", "0.1"], ["--disturbance", "expected 3"]),
    (["pendulum"], ["pendulum", "task"]),
], ids=["mistyped-model", "force-limit-length", "disturbance-length", "no-task"])
def test_refused_run_leaves_nothing(args, words, flexarm_run, tmp_path):
    out = tmp_path / "run"
    _refused(flexarm_run(["run"] + args + ["--out", out]), *words)
    assert list(tmp_path.iterdir()) == []


def test_out_must_not_be_an_existing_result_or_file(flexarm_run, flex2, tmp_path):
    result = tmp_path / "result"
    result.mkdir()
    (result / "summary.json").write_text('{"state": "done"}\n')
    _refused(flexarm_run(["run", flex2, "--out", result]), "--out", "not empty")
    assert json.loads((result / "summary.json").read_text()) == {"state": "done"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result"]
    afile = tmp_path / "file.txt"
    afile.write_text("keep\n")
    _refused(flexarm_run(["run", flex2, "--out", afile]), "--out", "a file exists")
    assert afile.read_text() == "keep\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt", "result"]


def test_a_run_is_staged_and_moved_into_place(flexarm_run, flex2, tmp_path):
    """While it runs, only ``OUT.incomplete-*`` exists; at the end OUT is complete (an
    empty OUT made beforehand is fine) and nothing else is left beside it.

    After the 'ready after' line the run still has 1051 lock-step steps, reading the bag
    back and five plots ahead (seconds on any machine); the look at the directory takes
    microseconds."""
    out = tmp_path / "run"
    out.mkdir()
    p = flexarm_run(["run", flex2, "--out", out, "--tail", "2"])
    p.wait_for_line(r"^ready after ")
    staged = list(tmp_path.glob("run.incomplete-*"))
    assert len(staged) == 1 and (staged[0] / "bag").is_dir()
    assert list(out.iterdir()) == []
    assert p.wait(timeout=240) == 0, p.text()
    assert sorted(x.name for x in tmp_path.iterdir()) == ["run"]
    s = json.loads((out / "summary.json").read_text())
    assert s["state"] == "done" and s["out_dir"] == str(out)
    assert s["bag"] == str(out / "bag") and (out / "bag" / "metadata.yaml").is_file()
    assert all(v.startswith(str(out) + "/") for v in s["plots"].values())
