"""The one CSV reading the measured response, the load records and the TMD schedules
share (fileio.read_csv_rows): the file's own line numbers, comments, a byte-order mark,
quoted fields, and refusals worded to follow the file's name."""

import pytest

from cdpr_tmd.errors import ConfigError
from cdpr_tmd.fileio import read_csv_rows


def fail(problem: str) -> ConfigError:
    return ConfigError("x.file", "F" + problem)


def test_line_numbers_count_comments_and_blank_lines(tmp_path):
    p = tmp_path / "a.csv"
    p.write_bytes(
        '\ufeff# a comment\n\nt_s, z1_m\n  # indented comment\n0, 1\n"1,5", 2\n,\n'.encode()
    )
    rows = read_csv_rows(p, 1000, fail)
    assert rows == [(3, ["t_s", "z1_m"]), (5, ["0", "1"]), (6, ["1,5", "2"])]


@pytest.mark.parametrize(
    ("make", "problem"),
    [
        (lambda p: p.mkdir(), "F is a directory"),
        (lambda p: p.write_bytes(b"\xff\xfe0,1\n"), "F: not UTF-8 text"),
        (lambda p: p.write_bytes(b"0,1\n" * 100), "F is larger than 100 bytes"),
    ],
)
def test_refusals_name_the_problem_after_the_file(tmp_path, make, problem):
    p = tmp_path / "b.csv"
    make(p)
    with pytest.raises(ConfigError) as exc:
        read_csv_rows(p, 100, fail)
    assert exc.value.key == "x.file" and str(exc.value.message).startswith(problem)


def test_every_reader_names_the_line_as_the_file_numbers_it(tmp_path):
    from cdpr_tmd.model.loads import read_record
    from cdpr_tmd.model.schedule import read_schedule
    from cdpr_tmd.studies.measured import MeasuredFileError, read_measured_csv

    p = tmp_path / "r.csv"
    p.write_text("# header comes next\ntime,force\n0,0\n\n# gap\n1,x\n")
    with pytest.raises(ConfigError, match=r"line 6: not a number"):
        read_record(p)
    p.write_text("# schedule\nx_m,y_m,stiffness_N_per_m\n\n0,0,abc\n")
    with pytest.raises(ConfigError, match=r"line 4: not a number"):
        read_schedule(p)
    p.write_text("t_s,z1_m\n# c\n0,0\n0.1,y\n")
    with pytest.raises(MeasuredFileError, match=r"line 4: not two numbers"):
        read_measured_csv(p)
