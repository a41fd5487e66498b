"""Bad input to the visualization options of the command line: one line, status 2."""
import pytest

from flexarm_model.cli import main


@pytest.mark.parametrize("argv, match", [
    (["run", "--marker-rate", "0"], "--marker-rate: must be positive, got 0"),
    (["run", "--marker-rate", "-3"], "--marker-rate: must be positive"),
    (["run", "--marker-rate", "600"], "--marker-rate must be <= the control rate --rate = 500 Hz"),
    (["run", "--rate", "100", "--marker-rate", "101"], "--rate = 100 Hz, got 101"),
    (["run", "--deflection-scale", "-1"], "--deflection-scale: must not be negative"),
    (["animate", "/no/such/run"], "no such bag or run directory: /no/such/run"),
    (["animate", "/tmp", "--max-frames", "0"], "--max-frames must be >= 1"),
    (["record", "flexarm/tip"], "topic 'flexarm/tip' is not an absolute name"),
])
def test_bad_options_one_line(capsys, argv, match):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("flexarm: error:") and "\n" not in err and match in err, err


def test_animate_refuses_a_directory_that_is_no_bag(tmp_path, capsys):
    assert main(["animate", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "neither a rosbag2 directory" in err
