"""Opening FMU archives safely: checked before anything is extracted, extracted to a private temporary folder.

Refused, not sanitised: entries with absolute paths or ``..`` components, symbolic links, duplicate names,
archives larger than :data:`MAX_UNPACKED_BYTES` unpacked or with more than :data:`MAX_ENTRIES` entries, and
entries compressed more than :data:`MAX_RATIO` : 1 (zip bombs).
"""

from __future__ import annotations

import shutil
import stat
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

from .errors import FmuLoadError, UnsupportedFmu

MAX_UNPACKED_BYTES = 2 * 1024 ** 3
MAX_ENTRIES = 20_000
MAX_RATIO = 1000


def check_archive(path: str | Path) -> list[zipfile.ZipInfo]:
    """The archive's entries after every safety check; FmuLoadError naming the file and the entry otherwise."""
    path = Path(path)
    if not path.exists():
        raise FmuLoadError(f"FMU file {path} does not exist")
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise FmuLoadError(f"{path} is not a valid FMU archive (zip): {exc}") from None
    with zf:
        infos = zf.infolist()
    if len(infos) > MAX_ENTRIES:
        raise FmuLoadError(f"{path}: {len(infos)} entries, more than the {MAX_ENTRIES} allowed")
    seen, total = set(), 0
    for info in infos:
        name = info.filename
        p = PurePosixPath(name.replace("\\", "/"))
        if p.is_absolute() or name.startswith(("/", "\\")) or (len(name) > 1 and name[1] == ":"):
            raise FmuLoadError(f"{path}: entry {name!r} has an absolute path; refused")
        if ".." in p.parts:
            raise FmuLoadError(f"{path}: entry {name!r} leaves the archive folder ('..'); refused")
        mode = info.external_attr >> 16
        if stat.S_ISLNK(mode):
            raise FmuLoadError(f"{path}: entry {name!r} is a symbolic link; refused")
        key = str(p).rstrip("/")
        if key in seen:
            raise FmuLoadError(f"{path}: duplicate entry {name!r}; refused")
        seen.add(key)
        total += info.file_size
        if info.compress_size and info.file_size / info.compress_size > MAX_RATIO and info.file_size > 1 << 20:
            raise FmuLoadError(f"{path}: entry {name!r} expands {info.file_size / info.compress_size:.0f}:1 "
                               f"(zip bomb?); refused")
    if total > MAX_UNPACKED_BYTES:
        raise FmuLoadError(f"{path}: unpacks to {total} bytes, more than the {MAX_UNPACKED_BYTES} allowed")
    if "modelDescription.xml" not in seen:
        raise FmuLoadError(f"{path}: no modelDescription.xml at the archive root; not an FMU")
    return infos


def extract_fmu(path: str | Path, target: str | None = None) -> str:
    """Check, then extract the FMU into a new private folder (under ``target`` if given); returns that folder."""
    check_archive(path)
    d = tempfile.mkdtemp(prefix="eecosim-fmu-", dir=target)
    try:
        with zipfile.ZipFile(path) as zf:
            zf.extractall(d)
    except Exception as exc:
        shutil.rmtree(d, ignore_errors=True)
        raise FmuLoadError(f"cannot extract {path}: {exc}") from None
    return d


def read_description(path: str | Path):
    """The FMU's model description (fmpy's ModelDescription) after the archive checks; FmuLoadError or its
    subclasses naming the file otherwise."""
    from fmpy import read_model_description

    if not Path(path).is_dir():
        check_archive(path)
    try:
        return read_model_description(str(path), validate=False)
    except Exception as exc:
        raise FmuLoadError(f"cannot read the modelDescription.xml of {path}: {exc}") from None


def check_binary(path: str | Path, unzipdir: str | Path, model_identifier: str, fmi3: bool = False) -> Path:
    """The shared library for this platform in the extracted FMU; UnsupportedFmu/FmuLoadError otherwise."""
    from fmpy import platform, platform_tuple, sharedLibraryExtension

    plat = platform_tuple if fmi3 else platform
    lib = Path(unzipdir) / "binaries" / plat / (model_identifier + sharedLibraryExtension)
    if not lib.is_file():
        raise UnsupportedFmu(f"{path}: no binaries/{plat}/{model_identifier}{sharedLibraryExtension}")
    return lib


def load_error(path: str | Path, instance: str, exc: BaseException, unzipdir: str | Path | None = None) \
        -> FmuLoadError:
    """The FmuLoadError for a binary that failed to load (or instantiate), with the loader's message."""
    return FmuLoadError(f"cannot load the binary of {path} (instance {instance!r}): {exc}")
