"""Fault catalog items 1-7 (docs/faults.md §8): broken and malicious FMU archives are refused by
eecosim.engine.loader with an FmuLoadError naming the file and the entry, before anything is extracted (not sanitised),
and a failed extraction leaves no temporary folder behind."""

from __future__ import annotations

import io
import stat
import struct
import warnings
import zipfile
from pathlib import Path

import pytest

from eecosim.engine import loader
from eecosim.engine.errors import FmuLoadError
from eecosim.engine.loader import check_archive, extract_fmu, preflight_fmu
from eecosim.engine.slaves import FmuSlave


@pytest.fixture
def counter(fault_fmu) -> Path:
    return fault_fmu("counter")




def leftovers(d: Path) -> list[str]:
    return sorted(p.name for p in d.glob(loader.TEMP_PREFIX + "*"))


def entries_of(fmu: Path) -> list[tuple[str, bytes]]:
    with zipfile.ZipFile(fmu) as z:
        return [(i.filename, z.read(i)) for i in z.infolist()]


def write_zip(path: Path, entries, compression=zipfile.ZIP_DEFLATED) -> Path:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")            # duplicate names on purpose
        with zipfile.ZipFile(path, "w", compression) as z:
            for info, data in entries:
                z.writestr(info, data)
    return path


def with_extra(fmu: Path, dst: Path, *extra) -> Path:
    return write_zip(dst, entries_of(fmu) + list(extra))


def assert_refused_everywhere(bad: Path, match: str, systmp: Path, tmp_path: Path, cls=FmuLoadError):
    """check_archive, extract_fmu, preflight_fmu and FmuSlave all refuse ``bad``; nothing is extracted."""
    target = tmp_path / "target"
    target.mkdir(exist_ok=True)
    for call in (lambda: check_archive(bad), lambda: extract_fmu(bad, str(target)), lambda: preflight_fmu(bad),
                 lambda: FmuSlave(bad, "inst"), lambda: FmuSlave(bad, "inst", extract_dir=str(target))):
        with pytest.raises(cls, match=match) as err:
            call()
        assert str(bad) in str(err.value)
    assert leftovers(systmp) == [] and list(target.iterdir()) == []
    return err.value


# ---------------------------------------------------------------------------------------------------- item 1
def test_item01_not_a_zip_is_refused_and_nothing_extracted(tmp_path, systmp):
    bad = tmp_path / "robot.fmu"
    bad.write_text("this is a text file renamed to .fmu\n")
    err = assert_refused_everywhere(bad, "robot.fmu is not a ZIP archive", systmp, tmp_path)
    assert "starting with b'this is '" in str(err)


def test_item01_missing_file_and_folder_instead_of_file(tmp_path):
    with pytest.raises(FmuLoadError, match="ghost.fmu does not exist"):
        check_archive(tmp_path / "ghost.fmu")
    (tmp_path / "dir.fmu").mkdir()
    with pytest.raises(FmuLoadError, match="dir.fmu is not a regular file"):
        check_archive(tmp_path / "dir.fmu")


# ---------------------------------------------------------------------------------------------------- item 2
def test_item02_truncated_zip_names_the_entry_cut_off(counter, tmp_path, systmp):
    data = counter.read_bytes()
    names = [n for n, _ in entries_of(counter)]
    bad = tmp_path / "truncated.fmu"
    bad.write_bytes(data[:len(data) // 2])
    err = assert_refused_everywhere(bad, "truncated.fmu is a truncated ZIP archive", systmp, tmp_path)
    cut = str(err).split("entry '")[1].split("'")[0]
    assert cut in names and "is cut off" in str(err)


def _stored_copy(fmu: Path, dst: Path) -> Path:
    return write_zip(dst, entries_of(fmu), compression=zipfile.ZIP_STORED)


def _flip_byte_in(path: Path, member: str, compressed_offset: int = 10) -> None:
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as z:
        info = z.getinfo(member)
    nlen, xlen = struct.unpack_from("<HH", data, info.header_offset + 26)
    pos = info.header_offset + 30 + nlen + xlen + compressed_offset
    data[pos] ^= 0xFF
    path.write_bytes(bytes(data))


@pytest.mark.parametrize("stored", [True, False], ids=["stored", "deflated"])
def test_item02_corrupt_member_is_named_and_the_temp_dir_removed(counter, tmp_path, systmp, stored):
    bad = tmp_path / "crc.fmu"
    if stored:
        _stored_copy(counter, bad)
    else:
        bad.write_bytes(counter.read_bytes())
    member = "binaries/linux64/Counter.so"
    _flip_byte_in(bad, member, 4000)
    check_archive(bad)                               # the central directory is intact
    for call in (lambda: extract_fmu(bad), lambda: FmuSlave(bad, "inst"), lambda: preflight_fmu(bad)):
        with pytest.raises(FmuLoadError, match=f"crc.fmu: entry '{member}' is corrupt") as err:
            call()
        assert ("CRC" in str(err.value)) or ("zlib" in str(err.value).lower()) or ("error" in str(err.value))
    assert leftovers(systmp) == []                    # extraction started, and its folder was removed


def test_item02_entry_with_more_data_than_declared_is_refused(tmp_path, systmp):
    """A 'lying' zip: the headers declare 1000 bytes for an 8 MiB entry (ratio check passes)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription/>")
        z.writestr("resources/big.bin", b"\0" * (8 << 20))
    data = bytearray(buf.getvalue())
    info = zipfile.ZipFile(io.BytesIO(bytes(data))).getinfo("resources/big.bin")
    struct.pack_into("<I", data, info.header_offset + 22, 1000)
    cd = data.find(b"PK\x01\x02")
    while cd >= 0:
        nlen = struct.unpack_from("<H", data, cd + 28)[0]
        if bytes(data[cd + 46:cd + 46 + nlen]) == b"resources/big.bin":
            struct.pack_into("<I", data, cd + 24, 1000)
        cd = data.find(b"PK\x01\x02", cd + 4)
    bad = tmp_path / "liar.fmu"
    bad.write_bytes(bytes(data))
    assert check_archive(bad)
    with pytest.raises(FmuLoadError, match="liar.fmu: entry 'resources/big.bin' is"):
        extract_fmu(bad)
    assert leftovers(systmp) == []


# ---------------------------------------------------------------------------------------------- items 3 and 4
@pytest.mark.parametrize("entry, reason", [
    ("../../x", r"'\.\.' component"),
    ("binaries/linux64/../../../x", r"'\.\.' component"),
    ("resources/../../x", r"'\.\.' component"),
    ("/abs.txt", "absolute path"),
    ("/tmp/x", "absolute path"),
    ("C:/x.txt", "drive letter"),
    ("C:x.txt", "drive letter"),
    ("\\x.txt", "absolute path"),
    ("binaries\\linux64\\x.so", "backslash"),
    ("resources\\..\\..\\x", "backslash"),
])
def test_items03_04_unsafe_entry_names_are_refused_not_sanitised(counter, tmp_path, systmp, entry, reason):
    bad = with_extra(counter, tmp_path / "bad.fmu", (entry, b"pwned"))
    err = assert_refused_everywhere(bad, reason, systmp, tmp_path)
    assert repr(entry) in str(err) and "refused" in str(err)
    # nothing written anywhere: not under tmp_path, not where a sanitising extractor would have put it
    assert [p for p in tmp_path.rglob("*") if p.name in ("x", "x.txt", "abs.txt", "x.so")] == []
    assert not Path("/tmp/x").exists() or Path("/tmp/x").read_bytes() != b"pwned"


def test_item03_pythons_zipfile_would_have_sanitised_it(counter, tmp_path):
    """Why 'refused, not sanitised' matters: zipfile.extractall writes binaries/linux64/../../../up.txt as
    binaries/linux64/up.txt, quietly putting a file inside binaries/."""
    bad = with_extra(counter, tmp_path / "bad.fmu", ("binaries/linux64/../../../up.txt", b"pwned"))
    out = tmp_path / "zipfile-out"
    with zipfile.ZipFile(bad) as z:
        z.extractall(out)
    assert (out / "binaries" / "linux64" / "up.txt").read_bytes() == b"pwned"
    with pytest.raises(FmuLoadError, match="up.txt"):
        check_archive(bad)


def test_items03_04_extraction_stays_inside_even_if_a_check_were_missing(counter, tmp_path, monkeypatch):
    """Defence in depth: safe_extract refuses a target outside the folder on its own."""
    bad = with_extra(counter, tmp_path / "bad.fmu", ("../escape.txt", b"pwned"))
    infos = zipfile.ZipFile(bad).infolist()
    dest = tmp_path / "dest"
    dest.mkdir()
    with pytest.raises(FmuLoadError, match="'../escape.txt' leaves the extraction folder"):
        loader.safe_extract(bad, infos, dest)
    assert not (tmp_path / "escape.txt").exists()


# ---------------------------------------------------------------------------------------------------- item 5
def _symlink(name: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name)
    info.create_system = 3
    info.external_attr = (stat.S_IFLNK | 0o777) << 16
    return info


def _special(name: str, kind: int) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name)
    info.create_system = 3
    info.external_attr = (kind | 0o644) << 16
    return info


def test_item05_symlink_entry_is_refused_and_never_followed(counter, tmp_path, systmp):
    bad = with_extra(counter, tmp_path / "link.fmu", (_symlink("resources/passwd"), b"/etc/passwd"))
    err = assert_refused_everywhere(bad, "'resources/passwd' is a symbolic link", systmp, tmp_path)
    assert "never followed" in str(err)


def test_item05_other_special_files_and_encrypted_entries(counter, tmp_path, systmp):
    fifo = with_extra(counter, tmp_path / "fifo.fmu", (_special("resources/pipe", stat.S_IFIFO), b""))
    assert_refused_everywhere(fifo, "'resources/pipe' is a special file", systmp, tmp_path)
    locked = with_extra(counter, tmp_path / "enc.fmu", ("resources/secret.bin", b"x"))
    data = bytearray(locked.read_bytes())       # zipfile cannot write encrypted entries: set the flag bit
    cd = data.find(b"PK\x01\x02")
    while cd >= 0:
        nlen = struct.unpack_from("<H", data, cd + 28)[0]
        if bytes(data[cd + 46:cd + 46 + nlen]) == b"resources/secret.bin":
            data[cd + 8] |= 0x1
            data[struct.unpack_from("<I", data, cd + 42)[0] + 6] |= 0x1
        cd = data.find(b"PK\x01\x02", cd + 4)
    locked.write_bytes(bytes(data))
    assert_refused_everywhere(locked, "'resources/secret.bin' is encrypted", systmp, tmp_path)


# ---------------------------------------------------------------------------------------------------- item 6
def test_item06_zip_bomb_by_ratio_is_refused_before_extraction(counter, tmp_path, systmp):
    bad = with_extra(counter, tmp_path / "bomb.fmu", ("resources/zeros.bin", b"\0" * (16 << 20)))
    err = assert_refused_everywhere(bad, r"'resources/zeros.bin' expands \d+:1", systmp, tmp_path)
    assert "16777216 bytes" in str(err) and "zip bomb" in str(err)


def test_item06_total_size_over_the_limit_is_refused_with_the_sizes(counter, tmp_path, systmp, monkeypatch):
    total = sum(i.file_size for i in zipfile.ZipFile(counter).infolist())
    with pytest.raises(FmuLoadError, match=f"unpack to {total} bytes .*more than the 1000 bytes allowed"):
        check_archive(counter, max_bytes=1000)
    monkeypatch.setattr(loader.archive, "MAX_UNPACKED_BYTES", total - 1)
    assert_refused_everywhere(counter, f"unpack to {total} bytes", systmp, tmp_path)
    monkeypatch.setattr(loader.archive, "MAX_UNPACKED_BYTES", total)
    assert check_archive(counter)


def test_item06_too_many_entries(counter, tmp_path, systmp):
    many = [(f"resources/f{i}.txt", b"") for i in range(loader.MAX_ENTRIES)]
    bad = with_extra(counter, tmp_path / "many.fmu", *many)
    n = len(entries_of(counter)) + loader.MAX_ENTRIES
    assert_refused_everywhere(bad, f"{n} entries, more than the {loader.MAX_ENTRIES} allowed", systmp, tmp_path)


def test_item06_our_fmus_are_well_inside_the_limits(counter):
    for fmu in [counter, *sorted((Path(__file__).parents[2] / "fmus" / "build").glob("*.fmu"))]:
        infos = check_archive(fmu)
        assert sum(i.file_size for i in infos) < loader.MAX_UNPACKED_BYTES / 100
        assert len(infos) < loader.MAX_ENTRIES / 10


# ---------------------------------------------------------------------------------------------------- item 7
@pytest.mark.parametrize("first, second", [
    ("resources/a.txt", "resources/a.txt"),
    ("resources/a.txt", "resources/A.TXT"),
    ("resources/a.txt", "resources/./a.txt"),
    ("modelDescription.xml", "modelDescription.xml"),
])
def test_item07_duplicate_names_are_refused(counter, tmp_path, systmp, first, second):
    extra = [(second, b"two")] if first == "modelDescription.xml" else [(first, b"one"), (second, b"two")]
    bad = with_extra(counter, tmp_path / "dup.fmu", *extra)
    err = assert_refused_everywhere(bad, "duplicate entry name", systmp, tmp_path)
    assert repr(second) in str(err)


@pytest.mark.parametrize("file_entry, inside", [
    ("extra", "extra/linux64/x.so"),                 # a folder renamed onto a file (hypothesis found it in
    ("resources/data", "resources/DATA/table.csv"),  # test_fuzz_archive with 'binaries'), and in another case
])
def test_item07_a_file_that_other_entries_lie_inside_is_refused(counter, tmp_path, systmp, file_entry, inside):
    bad = with_extra(counter, tmp_path / "clash.fmu", (file_entry, b"a file"), (inside, b"in it"))
    err = assert_refused_everywhere(bad, "is a file, but entry", systmp, tmp_path)
    assert repr(file_entry) in str(err) and repr(inside) in str(err)


# ------------------------------------------------------------------------------------- extraction, clean-up
def test_extraction_is_private_and_removed_by_free(counter, systmp):
    s = FmuSlave(counter, "inst")
    d = Path(s.unzipdir)
    assert d.parent == systmp and d.name.startswith(loader.TEMP_PREFIX)
    assert stat.S_IMODE(d.stat().st_mode) == 0o700
    assert (d / "binaries" / "linux64" / "Counter.so").is_file()
    s.initialize(0.0, 1.0, {})
    s.do_step(0.0, 0.5)
    s.terminate()
    s.free()
    assert not d.exists() and leftovers(systmp) == []


def test_extraction_into_a_given_folder(counter, tmp_path):
    target = tmp_path / "runs" / "run-1"
    target.mkdir(parents=True)
    s = FmuSlave(counter, "inst", extract_dir=str(target))
    assert Path(s.unzipdir).parent == target
    s.free()
    assert list(target.iterdir()) == []


def test_an_extracted_folder_is_used_in_place_and_not_removed(counter, tmp_path):
    d = Path(extract_fmu(counter, str(tmp_path)))
    s = FmuSlave(d, "inst")
    s.initialize(0.0, 1.0, {})
    s.terminate()
    s.free()
    assert (d / "modelDescription.xml").is_file()       # not ours to remove


def test_the_ssp_reader_uses_the_same_checks(tmp_path):
    """eecosim.engine.formats.ssp refuses unsafe archives through eecosim.engine.loader.check_zip (one implementation)."""
    from eecosim.engine.errors import SystemFileError
    from eecosim.engine.formats.ssp import check_ssp_archive

    bad = write_zip(tmp_path / "bad.ssp", [("SystemStructure.ssd", b"<x/>"), ("resources\\a.fmu", b"")])
    with pytest.raises(SystemFileError, match=r"bad.ssp: entry 'resources\\\\a.fmu' contains a backslash"):
        check_ssp_archive(bad)
    bomb = write_zip(tmp_path / "bomb.ssp", [("SystemStructure.ssd", b"<x/>"), ("resources/z", b"\0" * (16 << 20))])
    with pytest.raises(SystemFileError, match="bomb.ssp: entry 'resources/z' expands"):
        check_ssp_archive(bomb)
