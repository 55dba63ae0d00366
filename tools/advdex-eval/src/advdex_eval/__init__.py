"""advdex-eval: MuJoCo DexH13 task trials with success rates, and the simulated demonstrations they learn from."""
