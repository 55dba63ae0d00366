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
kinematics:
  # The parallel gripper's kinematic tree (advdex_common.description; docs/sim-models.md), the one source of its
  # URDF and MuJoCo model. The root link `base` IS the end-effector frame: its origin is the tool centre point,
  # midway between the pads' contact faces, approach axis +z (the fingers point along it), jaw opening axis +y,
  # +x the palm normal of the mapping above. The actuated joint `width` slides finger_a along +y relative to
  # finger_b, so it is the distance between the pads (limits [0, 0.08] from the `joints` list above); finger_b
  # slides along -y from the base by width / 2 (coupled, ratio 0.5), which keeps the TCP centred between the
  # pads. Sizes are those of a generic 8 cm stroke gripper; masses (0.9 kg in all) and dynamics are assumed.
  joint_defaults: {effort: 40.0, velocity: 0.2, damping: 5.0, friction: 0.2, armature: 0.05}
  links:
    - name: base
      mass: 0.78
      geoms:
        - {type: box, size: [0.05, 0.13, 0.06], xyz: [0, 0, -0.085]}  # housing with the jaw guides
        - {type: cylinder, radius: 0.035, fromto: [0, 0, -0.135, 0, 0, -0.115]}  # mounting flange
    - {name: finger_b, mass: 0.05, geoms: [{type: box, size: [0.02, 0.008, 0.07], xyz: [0, -0.007, -0.02]}]}
    - {name: finger_b_pad, mass: 0.01, geoms: [{type: box, size: [0.018, 0.003, 0.03], xyz: [0, -0.0015, 0]}]}
    - {name: finger_b_tip}
    - {name: finger_a, mass: 0.05, geoms: [{type: box, size: [0.02, 0.008, 0.07], xyz: [0, 0.007, -0.02]}]}
    - {name: finger_a_pad, mass: 0.01, geoms: [{type: box, size: [0.018, 0.003, 0.03], xyz: [0, 0.0015, 0]}]}
    - {name: finger_a_tip}
  joints:
    # <finger>_tip_joint: fixed frames at the centre of each pad's contact face (the TCP is midway between them).
    - {name: finger_b_slide, type: prismatic, parent: base, child: finger_b, axis: [0, -1, 0], lower: 0.0,
       upper: 0.04, coupled_to: width, ratio: 0.5}
    - {name: finger_b_pad_joint, type: fixed, parent: finger_b, child: finger_b_pad}
    - {name: finger_b_tip_joint, type: fixed, parent: finger_b_pad, child: finger_b_tip}
    - {name: width, type: prismatic, parent: finger_b, child: finger_a, axis: [0, 1, 0]}
    - {name: finger_a_pad_joint, type: fixed, parent: finger_a, child: finger_a_pad}
    - {name: finger_a_tip_joint, type: fixed, parent: finger_a_pad, child: finger_a_tip}
  # finger_a rides on finger_b (its parent) but its root end slides along the housing's face.
  exclude_contacts: [[base, finger_a]]
