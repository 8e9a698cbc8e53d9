"""examples/python/train_residual_ppo.py runs a few thousand steps of
residual PPO on PyTorch and logs the episodes' return."""

import csv
import math
import subprocess
import sys

from conftest import ROOT


def test_training_example_runs_and_logs_the_return(tmp_path):
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "python" / "train_residual_ppo.py"),
         "--total-steps", "4096", "--num-envs", "4", "--num-steps", "256", "--episode-steps", "200",
         "--update-epochs", "2", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=900,
    )
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader(open(tmp_path / "metrics.csv")))
    assert len(rows) == 4, rows
    assert int(rows[-1]["global_step"]) == 4096
    # 1024 steps per update and 200-step episodes: every update ends episodes.
    for r in rows:
        assert int(r["episodes"]) >= 4
        assert math.isfinite(float(r["mean_return"])) and math.isfinite(float(r["value_loss"]))
    assert (tmp_path / "agent.pt").is_file()
    assert "return" in out.stdout
