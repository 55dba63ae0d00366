# Paxini DexH13 (right hand) as a JAAS embodiment, and the template for any robot hand (`--from hand:FILE`).
#
# Native vector per hand: wrist position (3, metres) + wrist axis-angle (3, radians) of the `wrist_frame` below,
# then the actuated joints in the order listed under `joints` (radians). The left hand is the mirror image
# (see docs/jaas.md, "Left hands").
#
# Each joint drives one or more JAAS slots:  slot = sign * scale * q + offset.
# from_jaas inverts every listed slot and takes their mean, then clips to [lower, upper] and reports the clipping.
name: dexh13
side: right
wrist_frame:
  # Pose of the native wrist (palm link) frame in the canonical wrist frame (MANO J0, model-frame axes):
  # fingers point along native +x = canonical -X, palm normal native +z = canonical -Y, thumb side native -y
  # = canonical +Z. The offset puts the middle finger's base (joint_0) on MANO's middle1 joint at rest.
  xyz: [0.04061, 0.00027, -0.00339]
  rotation:
    - [-1.0, 0.0, 0.0]
    - [0.0, 0.0, -1.0]
    - [0.0, -1.0, 0.0]
joints:
  # vendor order (docs/embodiments.md, "DexH13"): index 0,1,2 · middle 0,1,2 · ring 0,1,2 · thumb 0,1,2,3.
  # joint_3 of index/middle/ring is passive, coupled 1:1 to joint_2: it fills the `dip.z` slot.
  # At rest the DexH13 thumb's joints 2 and 3 turn about the palm normal, sweeping the tip across the palm toward
  # the fingers; on the canonical (MANO) thumb that motion is a negative rotation about y, not z (checked by
  # tests/common/test_description.py: each slot moves the tip within 60 degrees of the joint's own motion).
  - {name: index_0, lower: -0.35, upper: 0.35, slots: [{slot: index.mcp.y, sign: 1}]}
  - {name: index_1, lower: 0.0, upper: 1.57, slots: [{slot: index.mcp.z, sign: 1}]}
  - {name: index_2, lower: 0.0, upper: 1.57, slots: [{slot: index.pip.z, sign: 1}, {slot: index.dip.z, sign: 1}]}
  - {name: middle_0, lower: -0.35, upper: 0.35, slots: [{slot: middle.mcp.y, sign: 1}]}
  - {name: middle_1, lower: 0.0, upper: 1.57, slots: [{slot: middle.mcp.z, sign: 1}]}
  - {name: middle_2, lower: 0.0, upper: 1.57, slots: [{slot: middle.pip.z, sign: 1}, {slot: middle.dip.z, sign: 1}]}
  - {name: ring_0, lower: -0.35, upper: 0.35, slots: [{slot: ring.mcp.y, sign: 1}]}
  - {name: ring_1, lower: 0.0, upper: 1.57, slots: [{slot: ring.mcp.z, sign: 1}]}
  - {name: ring_2, lower: 0.0, upper: 1.57, slots: [{slot: ring.pip.z, sign: 1}, {slot: ring.dip.z, sign: 1}]}
  - {name: thumb_0, lower: -0.35, upper: 0.35, slots: [{slot: thumb.cmc.y, sign: 1}]}
  - {name: thumb_1, lower: 0.0, upper: 1.57, slots: [{slot: thumb.cmc.z, sign: 1}]}
  - {name: thumb_2, lower: 0.0, upper: 1.57, slots: [{slot: thumb.mcp.y, sign: -1}]}
  - {name: thumb_3, lower: 0.0, upper: 1.57, slots: [{slot: thumb.ip.y, sign: -1}]}
kinematics:
  # The kinematic tree of the right hand (advdex_common.description; docs/kinematics.md), the one source from
  # which its URDF and MuJoCo model are generated. Frames, origins and axes are those of the public URDF
  # (docs/embodiments.md, "DexH13"): palm link at the root, fingers along palm +x, thumb side -y, palm normal +z;
  # every joint turns about its own +z. The actuated joints' limits are the `joints` entries above (not repeated
  # here); the passive distal joints (<finger>_3) follow <finger>_2 1:1. Geoms are primitives sized from the link
  # lengths (capsule sizes: radius, and the axis segment `fromto` in the link frame). Masses: the public URDF's
  # sum to 0.22 kg, unrealistically light for a 13-motor hand; these are assumed values summing to 1.0 kg, most
  # of it in the palm, where the actuators sit. Joint dynamics below are assumed too (not vendor figures).
  joint_defaults: {effort: 1.2, velocity: 4.0, damping: 0.05, friction: 0.01, armature: 0.001}
  links:
    - {name: palm, mass: 0.45, geoms: [{type: box, size: [0.135, 0.095, 0.03], xyz: [0.0675, 0.0, 0.00175]}]}
    - {name: index_link_0, mass: 0.02, geoms: [{type: sphere, radius: 0.01}]}
    - {name: index_link_1, mass: 0.06, geoms: [{type: capsule, radius: 0.01, fromto: [0, 0, 0, 0.040, 0, 0]}]}
    - {name: index_link_2, mass: 0.04, geoms: [{type: capsule, radius: 0.0095, fromto: [0, 0, 0, 0.030, 0, 0]}]}
    - {name: index_link_3, mass: 0.02, geoms: [{type: capsule, radius: 0.009, fromto: [0, 0, 0, 0.012, 0, 0]}]}
    - {name: index_tip}
    - {name: middle_link_0, mass: 0.02, geoms: [{type: sphere, radius: 0.01}]}
    - {name: middle_link_1, mass: 0.06, geoms: [{type: capsule, radius: 0.01, fromto: [0, 0, 0, 0.040, 0, 0]}]}
    - {name: middle_link_2, mass: 0.04, geoms: [{type: capsule, radius: 0.0095, fromto: [0, 0, 0, 0.030, 0, 0]}]}
    - {name: middle_link_3, mass: 0.02, geoms: [{type: capsule, radius: 0.009, fromto: [0, 0, 0, 0.012, 0, 0]}]}
    - {name: middle_tip}
    - {name: ring_link_0, mass: 0.02, geoms: [{type: sphere, radius: 0.01}]}
    - {name: ring_link_1, mass: 0.06, geoms: [{type: capsule, radius: 0.01, fromto: [0, 0, 0, 0.040, 0, 0]}]}
    - {name: ring_link_2, mass: 0.04, geoms: [{type: capsule, radius: 0.0095, fromto: [0, 0, 0, 0.030, 0, 0]}]}
    - {name: ring_link_3, mass: 0.02, geoms: [{type: capsule, radius: 0.009, fromto: [0, 0, 0, 0.012, 0, 0]}]}
    - {name: ring_tip}
    - {name: thumb_link_0, mass: 0.02, geoms: [{type: sphere, radius: 0.011}]}
    - name: thumb_link_1
      mass: 0.03
      geoms: [{type: capsule, radius: 0.011, fromto: [0, 0, 0, 0.038999, 0.015063, -0.0215]}]
    - {name: thumb_link_2, mass: 0.06, geoms: [{type: capsule, radius: 0.01, fromto: [0, 0, 0, 0.065494, 0.000867, 0]}]}
    - {name: thumb_link_3, mass: 0.02, geoms: [{type: capsule, radius: 0.0095, fromto: [0, 0, 0, 0.012, 0, 0]}]}
    - {name: thumb_tip}
  joints:
    # <finger>_tip_joint: fixed frames at the fingertip pads, 0.012 m past joint_3 (the pads sit 0.010-0.015 m past it).
    - {name: index_0, parent: palm, child: index_link_0, xyz: [0.13528, -0.0315, 0.00175], rpy: [pi, 0, pi]}
    - {name: index_1, parent: index_link_0, child: index_link_1, rpy: [-pi/2, 0, pi]}
    - {name: index_2, parent: index_link_1, child: index_link_2, xyz: [0.040, 0, 0]}
    - {name: index_3, parent: index_link_2, child: index_link_3, xyz: [0.030, 0, 0], lower: 0.0, upper: 1.57,
       coupled_to: index_2, ratio: 1.0}
    - {name: index_tip_joint, type: fixed, parent: index_link_3, child: index_tip, xyz: [0.012, 0, 0]}
    - {name: middle_0, parent: palm, child: middle_link_0, xyz: [0.13528, 0.0, 0.00175], rpy: [pi, 0, pi]}
    - {name: middle_1, parent: middle_link_0, child: middle_link_1, rpy: [-pi/2, 0, pi]}
    - {name: middle_2, parent: middle_link_1, child: middle_link_2, xyz: [0.040, 0, 0]}
    - {name: middle_3, parent: middle_link_2, child: middle_link_3, xyz: [0.030, 0, 0], lower: 0.0, upper: 1.57,
       coupled_to: middle_2, ratio: 1.0}
    - {name: middle_tip_joint, type: fixed, parent: middle_link_3, child: middle_tip, xyz: [0.012, 0, 0]}
    - {name: ring_0, parent: palm, child: ring_link_0, xyz: [0.13528, 0.0315, 0.00175], rpy: [pi, 0, pi]}
    - {name: ring_1, parent: ring_link_0, child: ring_link_1, rpy: [-pi/2, 0, pi]}
    - {name: ring_2, parent: ring_link_1, child: ring_link_2, xyz: [0.040, 0, 0]}
    - {name: ring_3, parent: ring_link_2, child: ring_link_3, xyz: [0.030, 0, 0], lower: 0.0, upper: 1.57,
       coupled_to: ring_2, ratio: 1.0}
    - {name: ring_tip_joint, type: fixed, parent: ring_link_3, child: ring_tip, xyz: [0.012, 0, 0]}
    - {name: thumb_0, parent: palm, child: thumb_link_0, xyz: [0.039278, -0.0365, 0.00175], rpy: [pi, 0, pi]}
    - {name: thumb_1, parent: thumb_link_0, child: thumb_link_1, rpy: [-pi/2, 0, -1.584]}
    - {name: thumb_2, parent: thumb_link_1, child: thumb_link_2, xyz: [0.038999, 0.015063, -0.0215],
       rpy: [-pi/2, -0.0132, 0]}
    - {name: thumb_3, parent: thumb_link_2, child: thumb_link_3, xyz: [0.065494, 0.000867, 0]}
    - {name: thumb_tip_joint, type: fixed, parent: thumb_link_3, child: thumb_tip, xyz: [0.012, 0, 0]}
  # Link pairs that overlap by construction (the palm box reaches the finger bases) and are not parent and child.
  exclude_contacts: [[palm, index_link_1], [palm, middle_link_1], [palm, ring_link_1], [palm, thumb_link_1]]
