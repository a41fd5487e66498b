"""modelfile.parse_file: the mapping of a YAML file read as model files are, nothing built."""
import pytest

from flexarm_model import ModelError
from flexarm_model.modelfile import load_file, parse_file

from paths import FLEX2


def test_the_mapping_of_a_model_file_builds_the_same_model():
    from flexarm_model.modelfile import build
    data = parse_file(FLEX2)
    assert isinstance(data, dict) and {"nodes", "elements", "task"} <= set(data)
    assert build(data, str(FLEX2)).n_q == load_file(FLEX2).n_q


def test_yaml12_floats_and_duplicate_keys(tmp_path):
    f = tmp_path / "a.yaml"
    f.write_text("E: 2.1e11\nG: 8e10\n")
    assert parse_file(f) == {"E": 2.1e11, "G": 8e10}
    f.write_text("a: 1\nb: 2\na: 3\n")
    with pytest.raises(ModelError, match=r"a.yaml: line 3, column 1: malformed YAML: .*"
                                         r"duplicate key 'a' \(first at line 1\)") as err:
        parse_file(f)
    assert "\n" not in str(err.value)


def test_malformed_names_the_file_line_and_column(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("nodes: [a, b\n")
    with pytest.raises(ModelError, match=r"bad.yaml: line 2, column 1: malformed YAML"):
        parse_file(f)


def test_not_utf8_and_too_large(tmp_path):
    f = tmp_path / "bin.yaml"
    f.write_bytes(b"a: \xff\n")
    with pytest.raises(ModelError, match=r"bin.yaml: not a UTF-8 text file \(byte 3"):
        parse_file(f)
    from flexarm_model.modelfile import MAX_FILE_BYTES
    big = tmp_path / "big.yaml"
    big.write_text("#" * (MAX_FILE_BYTES + 1))
    with pytest.raises(ModelError, match=r"larger than the limit .* for a sweep spec"):
        parse_file(big, kind="sweep spec")


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError):
        parse_file(tmp_path / "none.yaml")
