"""README's two set-up commands are exactly what CI runs."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.skipif(not (ROOT / ".ci" / "run").exists(), reason="needs the source tree")
def test_ci_runs_the_readme_commands():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    block = readme.split("## Set-up: two commands", 1)[1].split("## ", 1)[0]
    commands = re.findall(r"```sh\n(.+?)\n```", block, flags=re.S)
    assert len(commands) == 2
    for cmd in commands:
        assert cmd.strip() in ci.splitlines(), cmd
