"""The paper's numbers, printed beside ours (its Tables 1-3; the few-shot figure gives no numbers, only that
Ours succeeds zero-shot where pi0.5 and VITRA do not). Table 1 in mm, Tables 2 and 3 in %."""

from __future__ import annotations

TABLE1_INITIAL_DISTANCE = {"OmniShare-Unseen": 22.4, "HOI4D": 20.2}  # mm, the hand before prediction
TABLE1 = {  # row -> split -> (d_h-o, MPJPE, MWTE)
    "VITRA": {"OmniShare-Unseen": (20.1, 16.2, 14.8), "HOI4D": (16.3, 13.7, 11.5)},
    "w/o OmniShare": {"OmniShare-Unseen": (19.8, 15.7, 14.2), "HOI4D": (15.6, 14.1, 11.3)},
    "w/o Adv": {"OmniShare-Unseen": (6.4, 4.9, 4.2), "HOI4D": (13.9, 13.3, 10.8)},
    "Ours": {"OmniShare-Unseen": (3.2, 2.8, 2.5), "HOI4D": (10.5, 7.2, 6.1)},
}
TABLE2_COLUMNS = (
    "Grasp Single Object",
    "Multi-Object Grasp",
    "Pour Water",
    "Push Cube",
    "Stack Bottle",
    "Unseen Objects",
    "Unseen Environment",
)
TABLE2 = {
    "pi0.5": (75.0, 60.0, 55.0, 85.0, 60.0, 35.0, 45.0),
    "VITRA": (70.0, 65.0, 40.0, 90.0, 70.0, 40.0, 35.0),
    "w/o Pre-train": (35.0, 20.0, 10.0, 50.0, 25.0, 5.0, 0.0),
    "w/o OmniShare": (75.0, 55.0, 45.0, 85.0, 65.0, 25.0, 20.0),
    "w/o Adv": (70.0, 60.0, 40.0, 80.0, 50.0, 15.0, 30.0),
    "Ours": (80.0, 70.0, 55.0, 90.0, 70.0, 50.0, 60.0),
}
TABLE3_COLUMNS = ("Box Doll", "Press Button", "Move Bottle", "Tool Use")
TABLE3 = {
    "pi0.5": (30.0, 50.0, 30.0, 0.0),
    "VITRA": (40.0, 45.0, 25.0, 20.0),
    "w/o Adv (Pre-train)": (50.0, 35.0, 35.0, 15.0),
    "w/o Adv (Post-train)": (25.0, 30.0, 15.0, 5.0),
    "Ours": (60.0, 70.0, 45.0, 30.0),
}
FEWSHOT_SHOTS = (0, 5, 20)
FEWSHOT_CLAIM = "Ours > 0 at 0 demonstrations, where pi0.5 and VITRA are at 0; w/o Adv drops more than w/o OmniShare"
