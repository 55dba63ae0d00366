"""advdex-eval: Run MuJoCo DexH13 task trials with success rates, and generate the simulated human, DexH13 and gripper demonstrations the policy learns from."""
