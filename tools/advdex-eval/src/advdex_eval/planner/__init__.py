"""The scripted planner: one planner written in JAAS (wrist waypoints of the hand's grip, finger postures of its
pinch synergy) for every embodiment, registered as ``--policy scripted`` (docs/planner.md)."""

from advdex_eval.planner.policy import ScriptedPolicy

__all__ = ["ScriptedPolicy"]
