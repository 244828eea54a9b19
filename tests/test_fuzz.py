"""Every parser people feed, given mutated real files (nao_guide/bench/fuzz.py, Hypothesis): accepted, or
refused with the product's error naming the file -- never a traceback. A few hundred cases a parser here;
`nao-guide bench fuzz` runs ten thousand."""

from __future__ import annotations

from pathlib import Path

import pytest

from nao_guide.bench.fuzz import PARSERS, fuzz_parser
from nao_guide.core.tomlfile import FileProblem
from nao_guide.core.vision.calibration import load_calibration

CASES = 300


@pytest.mark.parametrize("parser", PARSERS)
def test_mutated_files_are_accepted_or_refused_with_the_file_named_never_a_traceback(
        parser: str, tmp_path: Path) -> None:
    tally = fuzz_parser(parser, CASES, seed=7, work=tmp_path)
    assert tally.cases == CASES
    assert not tally.crashes, tally.crashes
    assert tally.refused > 0  # the mutations do break files: the check is not vacuous


def test_a_calibration_whose_camera_matrix_is_3x2_names_the_file_the_line_and_the_fix(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
                    "   rows: 3\n   cols: 2\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240. ]\n"
                    "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
                    "   data: [ 0., 0., 0., 0., 0. ]\n")
    with pytest.raises(FileProblem, match=r"bad.yaml.*camera_matrix.*not 3x3.*--"):
        load_calibration(path)
    path.write_text(path.read_text().replace("cols: 2", "cols: 3"))  # 3x3 with six numbers
    with pytest.raises(FileProblem, match=r"bad.yaml:9: a 3x3 matrix with 6 numbers"):
        load_calibration(path)
