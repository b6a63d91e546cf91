"""``pszoo render`` of an episodic task: the CLI builds the env, the renderer takes it (no registry
lookup below the registry), bad parameters are a clear error with exit code 2."""

from __future__ import annotations

import numpy as np
from PIL import Image

from benchmarks.cli import main as cli_main


def test_render_episodic_task_moves_the_arm_and_rejects_bad_params(tmp_path, capsys):
    params = tmp_path / "w.npy"
    np.save(params, np.tile([1.5, 0.5, -0.5], 5))  # hole reacher: 5 joints x 3 basis functions
    out = tmp_path / "ep.gif"
    assert cli_main(["render", "pszoo/HoleReacherProMP-v0", "--out", str(out), "--params", str(params)]) == 0
    im = Image.open(out)
    assert im.n_frames > 2
    first = np.asarray(im.convert("RGB"), dtype=int)
    im.seek(im.n_frames - 1)
    last = np.asarray(im.convert("RGB"), dtype=int)
    assert (np.abs(first - last).sum(axis=-1) > 0).sum() > 200  # the arm's pixels moved

    np.save(params, np.zeros(7))
    assert cli_main(["render", "pszoo/HoleReacherProMP-v0", "--out", str(out), "--params", str(params)]) == 2
    assert "15 values" in capsys.readouterr().err
