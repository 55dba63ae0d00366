# A 7-DoF arm with a parallel gripper as a JAAS embodiment (per arm).
#
# Native vector per arm: end-effector (tool centre point, between the jaw pads) position (3, metres) +
# axis-angle (3, radians), then the jaw opening width in metres.
#
# The width drives one thumb and one index flexion slot by a linear, monotone map (closing = flexing):
#   index.mcp.z = 1.2 * (1 - width / 0.08),   thumb.mcp.z = 0.8 * (1 - width / 0.08)
# (slot = sign * scale * q + offset). The inverse takes the mean of both slots' inverses, so a JAAS vector from
# a human hand opens the jaw as far as its index and thumb are extended.
name: gripper
side: right
wrist_frame:
  # Pose of the end-effector frame in the canonical wrist frame: approach axis native +z = canonical -X
  # (along the fingers), jaw opening axis native +y = canonical +Z (thumb side), native +x = canonical -Y
  # (palm normal). The tool centre point sits 9.5 cm along the fingers and 2 cm in front of the palm.
  xyz: [-0.095, -0.02, 0.0]
  rotation:
    - [0.0, 0.0, -1.0]
    - [-1.0, 0.0, 0.0]
    - [0.0, 1.0, 0.0]
joints:
  - name: width
    lower: 0.0
    upper: 0.08
    slots:
      - {slot: index.mcp.z, sign: -1, scale: 15.0, offset: 1.2}
      - {slot: thumb.mcp.z, sign: -1, scale: 10.0, offset: 0.8}
