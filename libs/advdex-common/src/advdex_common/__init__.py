"""AdvDex shared library: JAAS, rotations, canonical hand kinematics, embodiments and stores."""
