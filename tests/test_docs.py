"""The documentation holds: every link in the README and in docs/ resolves to a file of
the repository, and every command it shows (``python -m master CMD --option``) is one the
command line has, with options that command takes (``python -m master.x.y``: a module
that exists)."""
from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

from conftest import REPO

DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]


def _links(path: Path) -> list[str]:
    text = path.read_text(encoding="utf-8")
    return re.findall(r"\]\(([^)\s]+)\)", text)


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_link_resolves(doc):
    broken = []
    for link in _links(doc):
        if re.match(r"[a-z]+://|mailto:", link):
            continue
        target = link.split("#", 1)[0]
        if target and not (doc.parent / target).exists():
            broken.append(link)
    assert not broken, f"{doc.relative_to(REPO)}: links to nothing: {broken}"


def _shown_commands(doc: Path) -> list[str]:
    """The command lines a document shows: its code spans and code blocks' lines that
    run ``python -m master``."""
    text = doc.read_text(encoding="utf-8")
    spans = re.findall(r"`([^`\n]+)`", text)
    for block in re.findall(r"```[a-z]*\n(.*?)```", text, re.S):
        spans += block.splitlines()
    return [s.replace("\\|", "|") for s in spans if "python -m master" in s]


_GROUP_FLAGS = {"-q", "--quiet", "-v", "--verbose", "--version", "-h", "--help"}


def _check(line: str, problems: list[str]) -> None:
    from master.cli import main

    tokens = line.split()
    at = tokens.index("-m") + 1
    module = tokens[at]
    if module != "master":                       # python -m master.library.native ...
        try:
            found = importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:              # a package on its way is missing
            found = False
        if not found:
            problems.append(f"{line}: no module {module}")
        return
    rest = [t for t in tokens[at + 1:]]
    while rest and rest[0] in _GROUP_FLAGS:
        rest.pop(0)
    if not rest or not re.fullmatch(r"[a-z][a-z-]*", rest[0]):
        return                                   # python -m master --version, or prose
    name, args = rest[0], rest[1:]
    command = main.commands.get(name)
    if command is None:
        problems.append(f"{line}: no command {name!r}")
        return
    known = {o for p in command.params for o in (*p.opts, *p.secondary_opts)}
    known |= {"-h", "--help"}
    for arg in args:
        if arg.startswith("#"):                  # a comment in a code block
            break
        for opt in re.findall(r"(?:^|[\[|(])(--?[a-zA-Z][\w-]*)", arg):
            if opt not in known:
                problems.append(f"{line}: {name} has no option {opt}")


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_command_shown_is_the_clis(doc):
    problems: list[str] = []
    for line in _shown_commands(doc):
        _check(line, problems)
    assert not problems, f"{doc.relative_to(REPO)}: " + "; ".join(problems)


def test_the_check_finds_a_wrong_command_and_option():
    problems: list[str] = []
    _check("python -m master rnu square", problems)
    _check("python -m master run square --plott", problems)
    _check("python -m master.no.such.module", problems)
    _check("python -m master run square --plot --forces -q", problems)
    assert len(problems) == 3, problems
