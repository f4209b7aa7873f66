"""The Critterbot log reader: the vendored real log, and every malformed input named by line."""

from __future__ import annotations

import gzip
import hashlib

import numpy as np
import pandas as pd
import pytest

from horde.logs import LogFormatError
from horde.logs.critterbot import read_critterbot_log
from horde.provenance import REPO_ROOT

REAL_LOG = REPO_ROOT / "data" / "raw" / "critterbot" / "wandering-2010-10-05.crtrlog.gz"
REAL_SHA256 = "81484cffb76e16bd5dbb3b46a9ed06a0c9b8232eaf7c6f4f69c594a616cfed24"


def test_the_vendored_log_is_the_original_and_reads_whole() -> None:
    raw = gzip.decompress(REAL_LOG.read_bytes())
    assert hashlib.sha256(raw).hexdigest() == REAL_SHA256
    frame = read_critterbot_log(REAL_LOG)
    assert frame.shape == (9998, 64)  # 9,999 rows less the one placeholder row (line 2)
    assert frame.attrs["first_line"] == 3
    assert frame["LocalTime"].dtype == np.int64
    assert (frame["PowerSource"] >= 0).all() and (np.diff(frame["LocalTime"]) > 0).all()
    # the same numbers as pandas' own parser of the file, less the placeholder rows
    reference = pd.read_csv(REAL_LOG, sep=" ")
    reference = reference[reference["PowerSource"] >= 0].reset_index(drop=True)
    pd.testing.assert_frame_equal(frame, reference, check_exact=True)


HEADER = "LocalTime PowerSource MotorSpeed0\n"
ROW_1 = "1000 -1.0 -1.0\n"
ROW_2 = "1005 1.0 0.0\n"
ROW_3 = "1015 1.0 3.0\n"


def test_a_small_log_drops_its_placeholder_rows(tmp_path) -> None:
    path = tmp_path / "small.crtrlog"
    path.write_text(HEADER + ROW_1 + ROW_1.replace("1000", "1001") + ROW_2 + ROW_3 + "\n")
    frame = read_critterbot_log(path)
    assert frame["LocalTime"].tolist() == [1005, 1015]
    assert frame["MotorSpeed0"].tolist() == [0.0, 3.0]
    assert frame.attrs["first_line"] == 4


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", r"line 1: the file is empty"),
        (HEADER, r"line 1: the header names the columns but no step follows"),
        ("LocalTime MotorSpeed0\n1 2\n", r"line 1: the header lacks \['PowerSource'\]"),
        ("LocalTime PowerSource PowerSource\n1 1 1\n", r"line 1, column 3: .*'PowerSource' is rep"),
        (HEADER + ROW_2 + "1010 1.0 2.0 7.0\n", r"line 3, column 4: 4 fields .* extra field '7.0'"),
        (HEADER + ROW_2 + "1010 1.0\n", r"line 3, column 3 'MotorSpeed0': 2 fields .* no value"),
        (HEADER + ROW_2 + "1010 1.0 fast\n", r"line 3, column 3 'MotorSpeed0': 'fast' is not a"),
        (HEADER + ROW_2 + "1010 1.0 nan\n", r"line 3, column 3 'MotorSpeed0': 'nan' is not finite"),
        (HEADER + ROW_2 + "\n" + ROW_3, r"line 3: blank line"),
        (HEADER + ROW_3 + ROW_2, r"line 3, column 1 'LocalTime': time goes backwards"),
        (
            HEADER + ROW_2 + "1010.5 1.0 2.0\n",
            r"line 3, column 1 'LocalTime': '1010.5' is not a whole",
        ),
        (
            HEADER + ROW_2 + "1e300 1.0 2.0\n",
            r"line 3, column 1 'LocalTime': '1e300' is not a whole",
        ),
        (
            HEADER + ROW_2 + ROW_1.replace("1000", "1010"),
            r"line 3, column 2 'PowerSource': a placeh",
        ),
        (HEADER + ROW_1, r"line 2, column 2 'PowerSource': every step is a placeholder row"),
        (
            HEADER + ROW_1 + ROW_1.replace("1000", "1001"),
            r"line 3, column 2 'PowerSource': every step is a placeholder row",
        ),
    ],
)
def test_malformed_logs_name_the_file_line_and_column(tmp_path, text, match) -> None:
    path = tmp_path / "bad.crtrlog"
    path.write_text(text)
    with pytest.raises(LogFormatError, match=match) as info:
        read_critterbot_log(path)
    assert str(info.value).startswith(f"{path}, line ")


def test_gzip_problems_directories_and_missing_paths(tmp_path) -> None:
    cut = tmp_path / "cut.crtrlog.gz"
    cut.write_bytes(REAL_LOG.read_bytes()[:20000])
    with pytest.raises(LogFormatError, match=r"cut\.crtrlog\.gz, line \d+: the gzip data is cut"):
        read_critterbot_log(cut)
    plain = tmp_path / "plain.crtrlog.gz"
    plain.write_text(HEADER + ROW_2)
    with pytest.raises(LogFormatError, match=r"plain\.crtrlog\.gz: not a gzip file"):
        read_critterbot_log(plain)
    with pytest.raises(IsADirectoryError, match="is a directory"):
        read_critterbot_log(tmp_path)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_critterbot_log(tmp_path / "nope.crtrlog")
    binary = tmp_path / "binary.crtrlog"
    binary.write_bytes(HEADER.encode() + b"\xff\xfe 1 2\n")
    with pytest.raises(LogFormatError, match=r"line 2: is not UTF-8"):
        read_critterbot_log(binary)
