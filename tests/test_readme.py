"""Every command line the README documents is valid: its overrides compose and validate, its modules answer --help."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

import fpid
from fpid.config import Settings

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


@pytest.mark.parametrize("module", MODULES)
def test_each_documented_module_answers_help(module):
    result = subprocess.run([sys.executable, "-m", module, "--help"], cwd=ROOT, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert f"python -m {module}" in result.stdout
