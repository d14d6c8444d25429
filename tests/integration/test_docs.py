"""The documentation: the generated CLI page is fresh, every link inside the repository resolves
(file and anchor), no page links outside it, and the MkDocs site builds with --strict.

The link and anchor checks are this test's own (GitHub-style heading slugs), not MkDocs's, so
they hold for the README as GitHub shows it too.
"""
from __future__ import annotations

import importlib.util
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
REFRESH = ".venv/bin/python docs/gen_cli.py"
PAGES = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]

_FENCE = re.compile(r"^```.*?^```", re.S | re.M)
_CODE = re.compile(r"`[^`\n]*`")
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
_URL = re.compile(r"\bhttps?://|\bwww\.", re.I)


def _gen_cli():
    spec = importlib.util.spec_from_file_location("gen_cli", DOCS / "gen_cli.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _prose(text: str) -> str:
    """The text without fenced blocks and code spans (links are not taken from code)."""
    return _CODE.sub("", _FENCE.sub("", text))


def slug(heading: str) -> str:
    """GitHub's (and MkDocs toc's, for these headings) anchor of a heading."""
    s = re.sub(r"`|\*\*|\*|\[|\]\([^)]*\)", "", heading.strip()).lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def anchors(path: pathlib.Path) -> set[str]:
    out, seen = set(), {}
    for line in _FENCE.sub("", path.read_text()).splitlines():
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            base = slug(m.group(1))
            n = seen.get(base, 0)
            seen[base] = n + 1
            out.add(base if n == 0 else f"{base}-{n}")
    return out


def test_slug_matches_github_style():
    assert slug("`gcs plan` and `plan.json`") == "gcs-plan-and-planjson"
    assert slug("Mock vehicles (`sitl_mock`)") == "mock-vehicles-sitl_mock"
    assert slug("A five-minute tour") == "a-five-minute-tour"


def test_cli_reference_is_fresh():
    """docs/cli.md is exactly what the generator writes from today's parsers."""
    text = _gen_cli().render()
    committed = (DOCS / "cli.md").read_text()
    assert committed == text, f"docs/cli.md is stale: run {REFRESH} to refresh"


def test_cli_reference_lists_every_command_and_option():
    """Every subcommand of gcs and every option of each appears in the page (the generator
    cannot silently skip one)."""
    from gcs.cli import build_parser

    gen = _gen_cli()
    text = (DOCS / "cli.md").read_text()
    for name, _, sp in gen._subcommands(build_parser()):
        section = text.split(f"## `gcs {name}`", 1)
        assert len(section) == 2, f"gcs {name} missing from docs/cli.md"
        body = section[1].split("\n## ", 1)[0]
        for a in sp._actions:
            for opt in a.option_strings:
                if opt not in ("-h", "--help"):
                    assert f"`{opt}`" in body, f"gcs {name} {opt} missing from docs/cli.md"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_links_resolve_and_stay_inside(page):
    text = page.read_text()
    assert not _URL.search(text), f"{page.name}: a link or address outside the repository: " \
                                  f"{_URL.search(text).group(0)!r}"
    bad = []
    for target in _LINK.findall(_prose(text)):
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            bad.append(f"{target}: no file {dest.relative_to(ROOT) if dest.is_relative_to(ROOT) else dest}")
            continue
        if not dest.is_relative_to(ROOT):
            bad.append(f"{target}: outside the repository")
        elif anchor and (dest.suffix != ".md" or anchor not in anchors(dest)):
            bad.append(f"{target}: no heading #{anchor} in {dest.relative_to(ROOT)}")
    assert not bad, f"{page.relative_to(ROOT)}: broken links: " + "; ".join(bad)


def test_readme_keeps_the_two_commands_that_ci_runs():
    """The README's two commands are what .ci/run runs (it adds -q to pip only)."""
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    setup = "python3 -m venv .venv && .venv/bin/pip install -e '.[test]' && .venv/bin/gcs demo"
    tests = ".venv/bin/python -m pytest -q"
    assert f"```\n{setup}\n```" in readme and f"```\n{tests}\n```" in readme
    assert setup.replace("pip install -e", "pip install -q -e") in ci
    assert re.search(r"^" + re.escape(tests) + r"$", ci, re.M)


def test_mkdocs_builds_strict(tmp_path):
    if importlib.util.find_spec("mkdocs") is None:
        pytest.skip("mkdocs is not installed (pip install -e '.[docs]'): the site build is not checked")
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-f", str(ROOT / "mkdocs.yml"),
                        "-d", str(tmp_path / "site")], capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "site" / "cli" / "index.html").exists()
    assert (tmp_path / "site" / "scenario" / "index.html").exists()
