"""Every command line the README documents is valid: its overrides compose and validate, its modules answer --help."""

import re
import runpy
import shlex
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import fpid
from fpid.settings.settings import Settings

ROOT = Path(__file__).resolve().parents[1]


def documented_commands() -> list[str]:
    """`python -m ...` lines of the README's code blocks and inline code, continuation lines joined."""
    text = (ROOT / "README.md").read_text()
    inside, block = False, []
    for line in text.splitlines():
        if line.startswith("```"):
            inside = not inside
        elif inside:
            block.append(line)
    joined = "\n".join(block).replace("\\\n", " ")
    lines = [line.split("  #")[0].strip() for line in joined.splitlines() if line.strip().startswith("python -m")]
    inline = [" ".join(found.split()) for found in re.findall(r"`(python -m [^`]+)`", text)]
    return sorted(set(lines + [line.strip() for line in inline]))


def first_value(value: str) -> str:
    """One job's value of a sweep value: the first of a list, the start of a range."""
    value = value.strip("'\"")
    match = re.fullmatch(r"range\((-?\d+),.*\)", value)
    if match:
        return match.group(1)
    return value if value.startswith("[") else value.split(",")[0]


COMMANDS = documented_commands()
RUNS = [c for c in COMMANDS if c.startswith("python -m fpid.run") and "--config-dir" not in c]
MODULES = sorted({c.split()[2] for c in COMMANDS if not c.startswith("python -m fpid.run")})
ANALYSIS = sorted(f"analysis.{path.stem}" for path in (ROOT / "analysis").glob("*.py") if path.stem != "__init__")


def test_the_readme_documents_commands():
    assert len(RUNS) >= 8 and {"analysis.robustness", "analysis.aggregate", "analysis.runs"} <= set(MODULES)


@pytest.mark.parametrize("command", RUNS)
def test_each_documented_run_composes_and_validates(command):
    experiment, overrides = None, []
    for token in shlex.split(command)[3:]:
        if token in ("-m", "--multirun", "--help", "--cfg") or "=" not in token:
            continue
        key, _, value = token.partition("=")
        if key.startswith(("hydra", "+hydra")) or value.upper() in ("RUN", "RUN_DIR") or "RUN" in value:
            continue
        if key == "+experiment":
            experiment = value
            continue
        overrides.append(f"{key}={first_value(value)}")
    Settings.parse(fpid.compose(experiment, overrides))


@pytest.mark.parametrize("module", sorted(set(MODULES) | set(ANALYSIS)))
def test_each_documented_or_analysis_module_answers_help(module, monkeypatch, capsys):
    """As `python -m MODULE --help` runs it (runpy, as __main__), in this process: a process each cost 1.5 s."""
    monkeypatch.setattr(sys, "argv", [module, "--help"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the module may be imported already: runpy says so
        with pytest.raises(SystemExit) as stopped:
            runpy.run_module(module, run_name="__main__", alter_sys=True)
    assert stopped.value.code in (0, None), capsys.readouterr().err[-2000:]
    assert f"python -m {module}" in capsys.readouterr().out


def python_blocks(section: str) -> list[str]:
    """The ```python blocks of one README section."""
    text = (ROOT / "README.md").read_text()
    body = text.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", body, flags=re.S)


@pytest.mark.e2e
def test_the_from_python_section_runs_as_written(problem):
    """Its blocks, in order, with X and theta given (the names the text leaves to the reader)."""
    names = {"X": problem.baseline[None, :], "theta": problem.baseline}
    blocks = python_blocks("From Python")
    assert len(blocks) >= 2
    for block in blocks:
        exec(compile(block, "README.md", "exec"), names)
    assert names["result"].best_J < names["prob"].evaluate(names["prob"].baseline).J.iloc[0]


@pytest.mark.e2e
def test_the_store_is_reachable_after_a_plain_import_fpid():
    result = subprocess.run([sys.executable, "-c", "import fpid; print(fpid.store.read_run.__module__)"],
                            capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "fpid.store.tables"


def test_the_layout_names_every_module():
    """The README's Layout tree lists each module of fpid (by file name) and each subpackage."""
    layout = (ROOT / "README.md").read_text().split("\n## Layout\n", 1)[1].split("\n## ", 1)[0]
    missing = [str(path.relative_to(ROOT)) for path in sorted((ROOT / "fpid").rglob("*.py"))
               if path.name != "__init__.py" and path.name not in layout]
    missing += [f"fpid/{path.name}/" for path in (ROOT / "fpid").iterdir()
                if (path / "__init__.py").is_file() and f"{path.name}/" not in layout]
    assert missing == []
