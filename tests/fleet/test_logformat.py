"""Log formats from the file's content (then its suffix), gzip looked through; no Dask here."""

from __future__ import annotations

import gzip

import pytest
from fleet_helpers import FORMATS, HAVE_MF4

from roadest_can.canlog import iter_log
from roadest_can.errors import ConfigError, InputFileError
from roadest_can.logformat import LogFormat, LogKind, detect

EXPECTED = {
    "carA/paper.log": LogFormat(LogKind.CANDUMP),
    "carA/ice_patch.log.gz": LogFormat(LogKind.CANDUMP, gzipped=True),
    "carC/drive.asc": LogFormat(LogKind.ASC),
    "carC/drive.blf": LogFormat(LogKind.BLF),
    "carC/drive.trc": LogFormat(LogKind.TRC),
    "carC/drive.csv": LogFormat(LogKind.CSV),
    "carC/drive.blf.gz": LogFormat(LogKind.BLF, gzipped=True),
    "carC/blf_named.log": LogFormat(LogKind.BLF),  # the content wins over the suffix
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_format_comes_from_the_content(fleet_dir, name):
    assert detect(fleet_dir / name) == EXPECTED[name]


def test_every_format_reads_the_same_frames(fleet_dir):
    def frames(name: str) -> list[tuple[int, bytes]]:
        return [(f.arbitration_id, bytes(f.data)) for f in iter_log(fleet_dir / name)]

    reference = frames("carC/drive.blf")
    assert len(reference) > 1000
    for name in FORMATS:
        assert frames(name) == reference, name


def test_candump_by_content_whatever_the_name(fleet_dir, tmp_path):
    renamed = tmp_path / "trip.dat.gz"
    renamed.write_bytes(gzip.compress((fleet_dir / "carA/paper.log").read_bytes()))
    assert detect(renamed) == LogFormat(LogKind.CANDUMP, gzipped=True)
    assert list(iter_log(renamed)) == list(iter_log(fleet_dir / "carA/paper.log"))


def test_unknown_content_and_suffix_is_an_error_naming_the_file(tmp_path):
    odd = tmp_path / "notes.dat"
    odd.write_text("shopping list\n")
    with pytest.raises(ConfigError, match=r"notes\.dat: log format: not a CAN log"):
        detect(odd)


def test_unknown_content_falls_back_to_the_suffix(tmp_path):
    broken = tmp_path / "broken.log"
    broken.write_bytes(b"\x00\x01 not a line\n")
    assert detect(broken) == LogFormat(LogKind.CANDUMP)  # the candump reader names the line


@pytest.mark.skipif(not HAVE_MF4, reason="MF4 needs python-can's mf4 extra (asammdf)")
def test_mf4_by_content(fleet_dir):
    assert detect(fleet_dir / "carC/drive.mf4") == LogFormat(LogKind.MF4)


@pytest.mark.skipif(HAVE_MF4, reason="asammdf is installed: MF4 logs are read")
def test_mf4_without_asammdf_is_an_error_naming_the_extra(tmp_path):
    mf4 = tmp_path / "drive.dat"
    mf4.write_bytes(b"MDF     4.10    " + bytes(48))
    assert detect(mf4) == LogFormat(LogKind.MF4)
    with pytest.raises(InputFileError, match=r"drive\.dat: .*roadest-can\[mf4\]"):
        list(iter_log(mf4))
