"""The command line (``python -m pipeline``): every option explained, ``--version``, and
every command shown in README.md and docs/*.md accepted as written (by the pipeline's
parser, or Snakemake's with its profiles)."""

from __future__ import annotations

import argparse
import re
import shlex
from importlib.metadata import version

import pytest

from pipeline.__main__ import build_parser, main

from conftest import REPO

DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
PIPELINE = re.compile(r"(?:^|/|\s)python3? -m pipeline(?=\s|$)")
SNAKEMAKE = re.compile(r"(?:^|/)snakemake(?=\s|$)")


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def test_every_option_of_every_subcommand_has_help():
    parser = build_parser()
    missing = []
    for name, p in [("python -m pipeline", parser), *_subparsers(parser).items()]:
        for a in p._actions:
            if isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            if not (a.help or "").strip():
                missing.append(f"{name} {'/'.join(a.option_strings) or a.dest}")
    assert not missing, f"options without help: {missing}"


def test_version_is_the_installed_packages(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.split() == ["python", "-m", "pipeline",
                                               version("airship-servoelastic-pipeline")]


def _blocks(text: str) -> tuple[list[str], list[str]]:
    """A Markdown text's command lines (indented or fenced code, backslash continuations
    joined) and its inline code spans (outside code, within a paragraph)."""
    code, prose = [], []
    fenced, buf = False, ""
    for ln in text.splitlines():
        if ln.lstrip().startswith("```"):
            fenced = not fenced
            prose.append("")
            continue
        if fenced or ln.startswith("    "):
            prose.append("")
            ln = f"{buf} {ln.strip()}".strip() if buf else ln.strip()
            buf = ""
            if ln.endswith("\\"):
                buf = ln[:-1].strip()
            else:
                code.append(ln)
        else:
            prose.append(ln)
    spans = [" ".join(s.split()) for par in "\n".join(prose).split("\n\n")
             for s in re.findall(r"`([^`]+)`", par)]
    return code, spans


def _shown_commands() -> list[tuple[str, str, bool]]:
    """(file, command, whole) of every ``python -m pipeline`` and ``snakemake`` command in
    the docs; ``whole`` for a code line (a command to run as written), not for an inline
    mention (``python -m pipeline roa``)."""
    out = []
    for f in DOCS:
        code, spans = _blocks(f.read_text())
        for whole, lines in ((True, code), (False, spans)):
            for ln in lines:
                for seg in re.split(r"&&|;|\|", ln):
                    seg = seg.strip()
                    if PIPELINE.search(seg) or SNAKEMAKE.search(seg.split(" ")[0]):
                        out.append((f.name, seg, whole))
    return out


SHOWN = _shown_commands()


def test_the_docs_show_commands():
    """The extraction finds what the README shows (a broken one would pass everything)."""
    readme = [c for f, c, w in SHOWN if f == "README.md" and w]
    assert sum("python -m pipeline" in c for c in readme) >= 6
    assert any(c.endswith("snakemake --cores 2") for c in readme)


def _argv(command: str) -> list[str]:
    """The arguments after the program (``python -m pipeline``, ``snakemake``), as a shell
    splits them (comments dropped), without a synopsis's optional ``[...]`` parts and
    ``...``."""
    command = re.sub(r"\[[^\]]*\]", "", command)
    words = shlex.split(command, comments=True)
    start = next(i for i, w in enumerate(words)
                 if (w == "pipeline" and words[i - 1] == "-m") or SNAKEMAKE.search(w))
    return [w for w in words[start + 1:] if w != "..."]


@pytest.mark.parametrize("where,command,whole",
                         [c for c in SHOWN if PIPELINE.search(c[1])],
                         ids=lambda v: v if isinstance(v, str) and len(v) < 60 else None)
def test_a_shown_pipeline_command_parses(where, command, whole):
    parser = build_parser()
    argv = _argv(command)
    if not whole:  # a mention: its subcommand and options exist
        if not argv or argv[0].startswith("<"):
            return
        subs = _subparsers(parser)
        assert argv[0] in subs, f"{where}: `{command}`: no subcommand {argv[0]!r}"
        known = {o for a in subs[argv[0]]._actions for o in a.option_strings}
        unknown = [w for w in argv[1:] if w.startswith("--") and w.split("=")[0] not in known]
        assert not unknown, f"{where}: `{command}`: {argv[0]} has no option {unknown}"
        return
    try:
        parser.parse_args(argv)
    except SystemExit as e:
        pytest.fail(f"{where}: `{command}` is refused by python -m pipeline ({e})")


@pytest.mark.parametrize("where,command,whole",
                         [c for c in SHOWN if not PIPELINE.search(c[1])],
                         ids=lambda v: v if isinstance(v, str) and len(v) < 60 else None)
def test_a_shown_snakemake_command_parses(where, command, whole, monkeypatch):
    """Snakemake's own parser from the repository's root, with the profiles it reads
    (workflow/profiles/default, or the one --workflow-profile names): a misspelt option
    or profile key fails."""
    from snakemake.cli import parse_args

    monkeypatch.chdir(REPO)
    argv = _argv(command)
    for flag in ("--profile", "--workflow-profile"):  # Snakemake skips a missing one
        if flag in argv and argv[argv.index(flag) + 1] != "none":
            assert (REPO / argv[argv.index(flag) + 1] / "config.yaml").is_file(), \
                f"{where}: `{command}`: no profile {argv[argv.index(flag) + 1]}"
    try:
        parse_args(argv)
    except SystemExit as e:
        pytest.fail(f"{where}: `{command}` is refused by snakemake ({e})")
