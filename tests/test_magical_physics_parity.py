"""The port must move like the original MAGICAL: open-floor motion from rest, frame by frame, against the
sequences measured on the original (MAGICAL.md, "Motion parity")."""

import numpy as np
import pytest

from point_lerobot.envs.magical.parity import open_floor_motion

ORIGINAL = {
    # Forward stops at frame 5: after that the original's robots reach the walls.
    "forward": [0.0169, 0.0713, 0.1616, 0.2616, 0.3614],
    "backward": [0.0169, 0.0713, 0.1463, 0.2213, 0.2963, 0.3713, 0.4463, 0.5213],
    "left": [0.1951, 0.5076, 0.8201, 1.1326, 1.4451, 1.7576, 2.0701, 2.3826],
}
"""Mean displacement (forward, backward) or cumulative heading change in radians (left) after frames 1..N,
over 28 layouts of the original's MatchRegions-TestLayout-v0 with the robot within 0.3 of the centre."""
TOLERANCE = 0.02


@pytest.mark.parametrize("motion", list(ORIGINAL))
def test_open_floor_motion_matches_the_original_per_frame(motion):
    expected = np.array(ORIGINAL[motion])
    measured = open_floor_motion(motion, frames=len(expected), n_layouts=28)
    np.testing.assert_allclose(measured, expected, rtol=TOLERANCE)


def test_unknown_motion_raises_a_clear_error():
    with pytest.raises(ValueError, match="`motion` must be one of"):
        open_floor_motion("spin")
