#!/usr/bin/python3
"""Writes studies/tether/paper/: each of the paper's studies (studies/paper/fig*.json) with
the rigid tether replaced by a line that can go slack, tether_EA = 3e5 N (a 2 mm Dyneema
line; docs/model.md, "The elastic tether"), everything else as the paper's study has it.
docs/validation.md, "With a tether that cannot push", compares their grids with the rigid
ones.

    /usr/bin/python3 studies/tether/make_paper_slack.py    # rewrites studies/tether/paper/
    for s in studies/tether/paper/*.json; do build/kite sweep "$s" --output "out/$(basename "$s")"; done
"""
import json
import os

EA = 3e5  # N

HERE = os.path.dirname(os.path.abspath(__file__))
PAPER = os.path.join(HERE, "..", "paper")
OUT = os.path.join(HERE, "paper")


def main():
    os.makedirs(OUT, exist_ok=True)
    for name in sorted(os.listdir(PAPER)):
        if not (name.startswith("fig") and name.endswith(".json")):
            continue
        with open(os.path.join(PAPER, name)) as f:
            study = json.load(f)
        slack = {"name": study["name"] + "_slack",
                 "description": study["description"] + " With an elastic tether that can go slack: "
                                "tether_EA = 3e5 N (a 2 mm Dyneema line).",
                 "method": study.get("method", "orbit")}
        base = dict(study.get("base", {}))
        base["tether_EA"] = EA
        slack["base"] = base
        for key, value in study.items():
            if key not in slack:
                slack[key] = value
        with open(os.path.join(OUT, study["name"] + "_slack.json"), "w") as f:
            f.write(dumps(slack))


def dumps(study):
    """The study as the paper's files are written: a key a line, an axis or link a line."""
    lines = []
    for key, value in study.items():
        if isinstance(value, list):
            items = ",\n".join("    " + json.dumps(v) for v in value)
            lines.append(f"  {json.dumps(key)}: [\n{items}\n  ]")
        else:
            lines.append(f"  {json.dumps(key)}: {json.dumps(value)}")
    return "{\n" + ",\n".join(lines) + "\n}\n"


if __name__ == "__main__":
    main()
