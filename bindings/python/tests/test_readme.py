"""The README's Python example runs as pasted and prints what `fly` prints."""

import re

from conftest import ROOT, fly_json, run_python


def test_readme_example_runs_and_matches_the_cli(cli):
    text = (ROOT / "README.md").read_text()
    section = text[text.index("\n## Python\n") :]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    assert len([line for line in code.splitlines() if line.strip()]) <= 10
    out = run_python(code)
    assert out.returncode == 0, out.stderr
    t, l, e = out.stdout.split()
    rep = fly_json(cli, "--controller", "hinf", "--seed", "0")
    assert (int(t), float(l), float(e)) == (rep["T_steps"], rep["L_m"], rep["E"])
