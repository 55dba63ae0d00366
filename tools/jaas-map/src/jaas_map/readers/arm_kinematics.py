"""The wrist pose of an arm that records only joint angles: forward kinematics of the user's URDF
(``--urdf arm.urdf --ee-link NAME``) by pytorch-kinematics, in the URDF's base frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from advdex_common.errors import InputError


class ArmChain:
    """The serial chain from the URDF's root link to ``ee_link``."""

    def __init__(self, urdf: str, ee_link: str):
        import pytorch_kinematics as pk  # with torch, seconds to import: only a conversion with --urdf pays them
        import torch

        try:
            data = Path(urdf).read_bytes()
        except OSError as err:
            raise InputError(f"{urdf}: cannot read the URDF ({err.strerror})") from None
        try:
            links = pk.build_chain_from_urdf(data).get_frame_names(exclude_fixed=False)
        except Exception as err:  # the URDF parser raises whatever its XML and element code raise
            raise InputError(f"{urdf}: not a URDF pytorch-kinematics can load ({' '.join(str(err).split())})") from None
        if ee_link not in links:
            raise InputError(f"{urdf}: no link {ee_link!r} for --ee-link; the links are {', '.join(links)}")
        self.urdf = urdf
        self.chain = pk.build_serial_chain_from_urdf(data, ee_link).to(dtype=torch.float64)
        self.joint_names = tuple(self.chain.get_joint_parameter_names())

    def wrist_pose(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T, J) joint values in ``joint_names`` order (radians, metres for prismatic joints) -> the end
        effector's position (T, 3) and axis-angle rotation (T, 3) in the base frame."""
        import torch

        matrix = self.chain.forward_kinematics(torch.as_tensor(angles, dtype=torch.float64)).get_matrix().numpy()
        return matrix[:, :3, 3], Rotation.from_matrix(matrix[:, :3, :3]).as_rotvec()
