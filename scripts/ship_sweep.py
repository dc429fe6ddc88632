#!/usr/bin/env python3
"""Ship a sweep's operating points: ship_sweep.py DIR/operating_points.json PRESET OUT.json.

A sweep of a preset flown from its TOML file (`casx sweep --logic .../presets/PRESET.toml`, the
same bytes as the built-in preset, before a binary with the preset is built) records the file's
path; the shipped file names the preset, as `casx sweep --logic PRESET` would have.
"""
import json
import sys

src, preset, out = sys.argv[1:4]
d = json.load(open(src))
path = d["logic"]
assert path.endswith(f"/{preset}.toml"), path
d["logic"] = preset
d["command"] = d["command"].replace(path, preset)
with open(out, "w") as f:
    json.dump(d, f, indent=2)
    f.write("\n")
