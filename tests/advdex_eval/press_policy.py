"""A tiny test-only policy that really completes press_button with every hand: it moves a fingertip (the human
hand's and the DexH13's middle finger, the gripper's finger A) 9 cm above the button in 1 s, then lowers it at
6 cm/s until the button is pressed. Privileged (``bind_env``), time-based, deterministic; no images. Imported by
the demos tests and by their spawned workers (``tests.advdex_eval.press_policy:PressPolicy``)."""

from __future__ import annotations

import numpy as np

SITES = {"mano": "middle_tip", "dexh13": "middle_tip", "gripper": "finger_a_tip"}
TARGET = "tests.advdex_eval.press_policy:PressPolicy"


class PressPolicy:
    needs_image = False
    horizon = 8

    def __init__(self, context, argument=None):
        self.site = "right/" + SITES[context.embodiment]
        self.dt = 1.0 / context.control_hz

    def bind_env(self, env) -> None:
        self.env = env

    def reset(self, task: str, instruction: str) -> None:
        self.start = None

    def act(self, observation):
        state, mask = np.asarray(observation["state"], np.float64), observation["state_mask"]
        if self.start is None:
            self.start = state.copy()
            offset = self.env.data.site(self.site).xpos - state[0:3]
            self.above = np.asarray(self.env.info["button"]["pos"]) + [0.0, 0.0, 0.09] - offset
        times = observation["time"] + self.dt * np.arange(1, self.horizon + 1)
        chunk = np.repeat(self.start[None], self.horizon, axis=0)
        for k, t in enumerate(times):
            if t < 1.0:
                chunk[k, 0:3] = self.start[0:3] + (self.above - self.start[0:3]) * t
            else:
                chunk[k, 0:3] = self.above - [0.0, 0.0, min(0.08, 0.06 * (t - 1.0))]
        return chunk.astype(np.float32), mask
