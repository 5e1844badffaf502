"""The docs site builds with no warning, and every code example of the docs and the README runs.

* ``mkdocs build --strict`` (skipped only when mkdocs is not installed: the ``docs`` extra, part of ``test``);
* every ``python`` block runs as a script, every ``bash`` block's ``eecosim ...`` lines run as commands (in
  order, in one fresh folder that links the repository's ``fmus/`` and ``harness/``, so relative paths of the
  examples resolve and nothing is written into the repository) and must exit 0; each command and each python
  block is a child forked from a pre-imported interpreter (tests/zygote.py: what ``python -c`` gives, without
  its 1-2 CPU s of imports);
* a block that is not run says why, on the line before it: ``<!-- not run: REASON -->``; a bash block with any
  other command (pip, ecos, a pipe) must be marked so;
* the model page's table of the ISO/TS 15066 body regions is the code's.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])
NOT_RUN = re.compile(r"^<!-- not run: (.{10,}) -->$")
FENCE = re.compile(r"^```(\w*)")


def blocks():
    """(page, line, language, code, reason not run or None) of every fenced block of the pages."""
    out = []
    for page in PAGES:
        lines = page.read_text().split("\n")
        i = 0
        while i < len(lines):
            m = FENCE.match(lines[i])
            if not m:
                i += 1
                continue
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            prev = lines[i - 1].strip() if i else ""
            why = NOT_RUN.match(prev)
            out.append((page.relative_to(ROOT).as_posix(), i + 1, m.group(1), "\n".join(lines[i + 1:j]),
                        why.group(1) if why else None))
            i = j + 1
    return out


BLOCKS = blocks()
RUN = [b for b in BLOCKS if b[2] in ("python", "bash") and b[4] is None]


def _folder(tmp_path: Path) -> Path:
    for name in ("fmus", "harness"):
        (tmp_path / name).symlink_to(ROOT / name)
    return tmp_path


def test_every_block_has_a_language_and_every_unrun_one_a_reason():
    assert len(BLOCKS) > 30 and len(RUN) >= 15
    bare = [f"{p}:{n}" for p, n, lang, _, _ in BLOCKS if not lang]
    assert bare == [], "fenced blocks without a language (python, bash, toml, text, ...)"
    marked = {(p, n) for p, n, _, _, why in BLOCKS if why is not None}
    for page in PAGES:   # a marker stands right before a fence
        lines = page.read_text().split("\n")
        for k, line in enumerate(lines):
            if line.startswith("<!-- not run"):
                assert NOT_RUN.match(line.strip()), f"{page}:{k + 1}: '<!-- not run: REASON -->' with a reason"
                assert (page.relative_to(ROOT).as_posix(), k + 2) in marked, f"{page}:{k + 1}: not before a block"


@pytest.mark.parametrize("page, line, lang, code, why", RUN, ids=[f"{b[0]}:{b[1]}" for b in RUN])
def test_example_runs(page, line, lang, code, why, tmp_path, zygote, user_fmus):
    """The example as a reader runs it: with the FMUs a user gets (native where a C compiler is found)."""
    cwd = _folder(tmp_path)
    env = {**os.environ, "MPLBACKEND": "Agg"}
    if lang == "python":
        # a figure made without a path (Result.plot()) is kept in a new temporary folder for the reader to open:
        # this example's own, not the run's (whose leftovers the commands below are checked for)
        (tmp_path / "tmp").mkdir()
        env = {**env, "TMPDIR": str(tmp_path / "tmp")}
        r = zygote(env).run([], cwd=cwd, env=env, code=code)
        print(f"CPU {r.cpu:.2f} s: the python block")
        assert r.returncode == 0, f"{page}:{line}\n{r.stdout}\n{r.stderr}"
        return
    commands = [c for c in code.split("\n") if c.strip() and not c.lstrip().startswith("#")]
    assert commands, f"{page}:{line}: an empty bash block"
    for c in commands:
        args = shlex.split(c, comments=True)
        assert args[0] == "eecosim" and not set(args) & {"&&", "|", ";", ">"}, \
            f"{page}:{line}: {c!r} is not an eecosim command: mark the block '<!-- not run: REASON -->'"
        # python -c "from eecosim.cli import entry; entry()" ARGS, as the console script runs it
        r = zygote(env).run(args[1:], cwd=cwd, env=env, code="from eecosim.cli import entry; entry()")
        print(f"CPU {r.cpu:.2f} s: {c}")
        assert r.returncode == 0, f"{page}:{line}: {c}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"


def test_the_body_region_table_is_the_codes():
    from eecosim.models.body_regions import REGIONS

    text = (ROOT / "docs" / "model.md").read_text()
    rows = re.findall(r"^\| ([^|]+) \| `(\w+)` \| ([\d.]+) \| ([^|]+) \| ([\d.e+]+) \| ([\d.]+) \| ([\d.]+) \|$", text,
                      re.M)
    assert [r[1] for r in rows] == list(REGIONS)
    for label, name, F_s, transient, k, m_H, p_s in rows:
        reg = REGIONS[name]
        assert (label, float(F_s), float(k), float(m_H), float(p_s)) == (reg.label, reg.F_s, reg.k, reg.m_H, reg.p_s)
        assert transient == (f"{2 * reg.F_s:g}" if reg.transient_permitted else "not permitted")


def test_no_page_points_outside_the_repository_or_at_an_issue():
    pages = [*PAGES, ROOT / "fmus" / "README.md"]
    bad = [f"{p.relative_to(ROOT)}:{k + 1}" for p in pages for k, line in enumerate(p.read_text().split("\n"))
           if "../shared" in line or re.search(r"\bissue \d", line, re.I)]
    assert bad == []


def test_the_site_builds_without_a_warning(tmp_path):
    for module in ("mkdocs", "material", "mkdocstrings_handlers.python"):
        pytest.importorskip(module, reason="the docs extra is not installed")
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")], cwd=ROOT,
                       capture_output=True, text=True, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"}, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "WARNING" not in r.stderr
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    assert all(f'id="eecosim.api.{name}"' in api for name in ("run", "envelope", "Result", "build_fmus"))
