#!/usr/bin/python3
"""Writes the bad-input table of docs/reliability.md from tests/cli/bad_inputs.json (the data the
BadInputTable test runs). Usage: scripts/reliability_table.py  (rewrites the part between the markers)."""
import json
import pathlib

root = pathlib.Path(__file__).resolve().parent.parent
cases = json.loads((root / "tests/cli/bad_inputs.json").read_text())
doc = root / "docs/reliability.md"
begin, end = "<!-- bad-input table: begin (scripts/reliability_table.py) -->", "<!-- bad-input table: end -->"


def cell(text):
    return text.replace("|", "\\|").replace("\n", " ")


lines = [begin, "", f"{len(cases)} cases. `{{dir}}` is the case's fresh folder, `{{material}}` a valid material, "
         "`{photo}` a valid photo.", "", "| # | area | case | command | exit | message holds |", "|---|---|---|---|---|---|"]
for n, c in enumerate(cases, 1):
    words = ", ".join(f"`{cell(w)}`" for w in c["words"]) or "(success)"
    env = (c["env"] + " ") if c.get("env") else ""
    lines.append(f"| {n} | {c['area']} | {cell(c['what'])} | `{cell(env + 'matgraph ' + c['command'])}` | {c['code']} | {words} |")
lines += ["", end]
text = doc.read_text() if doc.exists() else ""
if begin in text and end in text:
    text = text[: text.index(begin)] + "\n".join(lines) + text[text.index(end) + len(end):]
else:
    text += "\n" + "\n".join(lines) + "\n"
doc.write_text(text)
print(f"{doc}: {len(cases)} cases")
