"""Frame-content checks shared by the render tests (imported explicitly; not a conftest)."""

from __future__ import annotations

import numpy as np

ARM_COLORS = np.array([(31, 119, 180), (214, 39, 40)])  # matplotlib's tab:blue (arm), tab:red (collided)


def arm_drawn_at_joints(env, frame: np.ndarray, joints: np.ndarray) -> None:
    """Assert the pixel under every joint ``(n_arms, n_links + 1, 2)`` of a hole-reacher frame has the
    arm colour (pixel positions through the axes' own data-to-display transform)."""
    ax = env.episode.renderer._fig.axes[0]
    disp = ax.transData.transform(np.asarray(joints, dtype=np.float64).reshape(-1, 2))
    h, w = frame.shape[:2]
    for (x, y), q in zip(disp, np.asarray(joints).reshape(-1, 2)):
        col, row = int(round(x)), int(round(h - y))
        assert 0 <= row < h and 0 <= col < w, q
        rgb = frame[row, col].astype(np.int64)
        assert np.abs(ARM_COLORS - rgb).sum(axis=1).min() < 60, (q, rgb)


def arm_mask(frame: np.ndarray) -> np.ndarray:
    """Pixels of the arm colours."""
    rgb = frame.astype(np.int64)
    return (np.abs(rgb[..., None, :] - ARM_COLORS).sum(-1) < 60).any(-1)
