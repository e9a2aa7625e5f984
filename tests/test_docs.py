"""The docs: their code runs, their commands parse, and they read as a reference (length, no lab-notebook history)."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted((ROOT / "docs").rglob("*.md")) + [ROOT / "README.md"]
FENCE = re.compile(r"```(\w*)\n(.*?)```", re.S)
HISTORY = re.compile(r"(session|issue)s? [0-9]", re.I)


def _blocks(kind: str):
    for page in PAGES:
        for i, (lang, body) in enumerate(b for b in FENCE.findall(page.read_text()) if b[0] == kind):
            yield pytest.param(page, body, id=f"{page.relative_to(ROOT)}:{i}")


def _prose(text: str) -> list[str]:
    """The paragraphs of a page: code blocks, tables, headings and images left out; each list item its own."""
    text = FENCE.sub("", text)
    paragraphs, current = [], []
    for line in text.splitlines() + [""]:
        stripped = line.strip()
        starts_item = bool(re.match(r"([-*]|\d+\.) ", stripped))
        if not stripped or stripped.startswith(("|", "#", "![", ":::")) or starts_item:
            if current:
                paragraphs.append(" ".join(current))
            current = [stripped] if starts_item else []
            continue
        current.append(stripped)
    return paragraphs


@pytest.mark.parametrize("page, code", list(_blocks("python")))
def test_python_blocks_run(page, code, tmp_path):
    """Every Python block of the docs runs as it is, in a fresh interpreter."""
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"{page.name}:\n{code}\n{done.stderr[-2000:]}"


@pytest.mark.parametrize("page, code", list(_blocks("bash")))
def test_harpy_wbc_commands_parse(page, code):
    """Every ``harpy-wbc`` command in the docs names a real subcommand, scenario and keys with valid values."""
    from harpy_wbc.cli import build_parser, parse_sets
    from harpy_wbc.scenarios import get_scenario

    parser = build_parser()
    for line in code.splitlines():
        words = shlex.split(line, comments=True)
        if not words or not words[0].endswith("harpy-wbc"):
            continue
        args = parser.parse_args(words[1:])
        if args.command == "run":
            get_scenario(args.name).resolve(parse_sets(args.set or []))


def test_no_history_in_the_reference():
    """Numbered rounds of work belong in CHANGELOG.md and commit bodies, not in the docs, code or tests."""
    found = []
    for folder in ("docs", "harpy_wbc", "tests", "benchmarks", "scenarios"):
        for path in (ROOT / folder).rglob("*"):
            if path.suffix in (".md", ".py", ".cpp", ".toml") and path.is_file():
                found += [f"{path.relative_to(ROOT)}: {m.group(0)}" for m in HISTORY.finditer(path.read_text())]
    found += [f"README.md: {m.group(0)}" for m in HISTORY.finditer((ROOT / "README.md").read_text())]
    assert not found, found[:20]


def test_docs_are_short_enough_to_read():
    """Under 15,000 words in all, and no paragraph over 120 words."""
    words = sum(len(FENCE.sub("", page.read_text()).split()) for page in PAGES)
    assert words < 15_000, words
    long = [(page.name, len(p.split()), p[:60]) for page in PAGES for p in _prose(page.read_text()) if len(p.split()) > 120]
    assert not long, long
