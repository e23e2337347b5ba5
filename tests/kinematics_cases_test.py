"""Kinematics cases the mutation run found untested: which pose and leg a fault report
names, a forward solve that starts from the pose it is given, its failure messages."""

from __future__ import annotations

import numpy as np
import pytest

from rig import kinematics
from rig.errors import KinematicsError
from rig.geometry import PlatformGeometry
from rig.kinematics import InverseKinematics, LegFault

GEOMETRY = PlatformGeometry()
POSE = np.array([[0.004, -0.003, 0.005, 0.1, -0.08, 0.3]])


def test_first_infeasible_names_the_first_pose_then_its_first_leg():
    faults = np.zeros((4, 6), dtype=np.uint8)
    faults[1, 4] = LegFault.SERVO_RANGE
    faults[3, 0] = faults[3, 2] = LegFault.NO_REAL_SOLUTION
    result = InverseKinematics(angles=np.zeros((4, 6)), faults=faults)
    assert result.first_infeasible() == (1, 4)
    with pytest.raises(KinematicsError, match=r"pose 1 is out of reach: leg 5: .*"
                                              r"\(2 of 4 poses infeasible\)"):
        result.require_feasible()


def test_forward_starts_from_the_pose_it_is_given():
    """From the exact pose one Newton iteration is more than enough; from home it is not."""
    angles = kinematics.inverse(GEOMETRY, POSE).angles
    np.testing.assert_allclose(kinematics.forward(GEOMETRY, angles, initial=POSE,
                                                  max_iterations=1), POSE, atol=1e-12)
    with pytest.raises(KinematicsError, match=r"did not converge for servo angles 0 \(1 of 1\) "
                                              r"in 1 iterations"):
        kinematics.forward(GEOMETRY, angles, max_iterations=1)


def test_forward_names_the_row_newton_cannot_solve():
    angles = kinematics.inverse(GEOMETRY, POSE).angles
    impossible = [1.5, -1.5, 1.5, -1.5, 1.5, -1.5]  # alternate horns up and down
    with pytest.raises(KinematicsError, match=r"Newton cannot make progress for servo angles 1$"):
        kinematics.forward(GEOMETRY, np.vstack([angles[0], impossible]))


def test_servo_angles_of_the_wrong_shape_are_named():
    with pytest.raises(KinematicsError, match=r"servo angles must have shape \(N, 6\), got \(5,\)"):
        kinematics.horn_tips(GEOMETRY, np.zeros(5))
