"""Loading FMUs safely: every load-time check (catalog items 1-18 of docs/faults.md §8), in five modules:
:mod:`.archive` (the ZIP file), :mod:`.description` (modelDescription.xml), :mod:`.binary` (the shared library),
:mod:`.packages` (PythonFMU's Python modules) and :mod:`.inspection` (all of it from the listing alone).

Archives (:func:`check_zip`, used for FMUs and, by :mod:`eecosim.engine.formats.ssp`, for SSP archives) are checked from their
central directory before anything is extracted and refused, not sanitised, when

* the file is not a ZIP archive (or is truncated: the entry cut off is named),
* an entry has an empty name, an absolute path, a drive letter, a backslash or a ``..`` component,
* an entry is a symbolic link or another special file, or is encrypted,
* two entries have the same name (compared after dropping ``.`` components and case folding),
* the archive has more than :data:`MAX_ENTRIES` entries, unpacks to more than :data:`MAX_UNPACKED_BYTES`, or an
  entry larger than :data:`RATIO_MIN_BYTES` is compressed more than :data:`MAX_RATIO` : 1 (zip bombs).

:func:`safe_extract` writes the checked entries one by one (never ``extractall``), checks that each resolved
target stays inside the folder, never writes more bytes than an entry declares and names the entry whose data is
corrupt (bad CRC, truncated). :func:`extract_fmu` extracts into a new private folder (``eecosim-fmu-*``, mode 0700)
and removes it again when extraction fails; :class:`eecosim.engine.slaves.FmuSlave` removes it in ``free()``.

``modelDescription.xml`` (:func:`read_description`; :func:`eecosim.engine.loader.cache.description` keeps what it
found across processes, :mod:`.records`, so a run whose FMUs were checked before imports neither lxml nor fmpy)
is parsed by a hardened lxml parser (no entity expansion, no
DTD, no network) and refused if it has a DOCTYPE; ``fmiVersion`` must be 2.0 or 3.x; the XML is then validated
against fmpy's XSD schema, checked for duplicate variable names and value references and by fmpy's semantic
checks, and every problem is reported at once with its line (and column) and variable name (fmpy's semantic
checks only warn, ``warnings``: PythonFMU 0.7 writes FMUs that fail some). Only then is it handed to fmpy, as
exactly the bytes that were checked.

:func:`check_binary` (after extraction) and :func:`preflight_fmu` (from the zip listing alone, without extracting
or loading anything) require ``binaries/<platform>/<modelIdentifier><ext>``; :func:`load_error` turns a failed
``dlopen`` into an FmuLoadError with a hint (wrong architecture, not a shared library, a missing dependency,
PythonFMU's libpython) and puts the process back into its working directory (fmpy leaves it in the FMU's removed
folder when dlopen fails).

PythonFMU FMUs run in the host's interpreter and import their modules by name into its shared ``sys.modules``.
The loader records the modules each one carries in ``resources/`` (the entry module included) with a digest of
their files, and refuses to load an FMU whose module of some name differs from the one another FMU brought into
this process, or from the host's own module of that name: the FMU would silently run that other code. Before the
first PythonFMU FMU loads it imports the host's ``pythonfmu`` (else the copy embedded in the FMU is imported from
its temporary folder) and it drops removed extraction folders from ``sys.path``. Our own FMUs (fmus/build.py)
bundle their code as ``eecosim_<Name>_<source hash>``, whose hash :func:`read_description` and
:func:`preflight_fmu` report (``bundle_hash``) for run metadata.
"""

from eecosim.engine.errors import FmuLoadError, FmuValidationError, UnsupportedFmu  # what the loader raises
from eecosim.engine.loader.archive import (MAX_ENTRIES, MAX_RATIO, MAX_UNPACKED_BYTES, MODEL_DESCRIPTION,
                                           RATIO_MIN_BYTES, TEMP_PREFIX, check_archive, check_zip, extract_fmu,
                                           safe_extract, verify_crc)
from eecosim.engine.loader.binary import binary_mismatch, check_binary, load_error
from eecosim.engine.loader.description import parse_xml, read_description
from eecosim.engine.loader.packages import claim_python_packages, python_packages
from eecosim.engine.loader.inspection import FmuInfo, check_fmu, preflight_fmu

__all__ = ["FmuLoadError", "FmuValidationError", "UnsupportedFmu", "MAX_ENTRIES", "MAX_RATIO", "MAX_UNPACKED_BYTES", "MODEL_DESCRIPTION", "RATIO_MIN_BYTES", "TEMP_PREFIX",
           "FmuInfo", "binary_mismatch", "check_archive", "check_binary", "check_fmu", "check_zip",
           "claim_python_packages", "extract_fmu", "load_error", "parse_xml", "preflight_fmu", "python_packages",
           "read_description", "safe_extract", "verify_crc"]
