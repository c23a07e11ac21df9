"""Reads a .wpilog with WPILib's own reader (robotpy-wpiutil's DataLogReader) and prints, as
JSON, every entry: its type, metadata, record count, first and last (timestamp, value), the
distinct runs of a string entry's values, and the extremes of a double entry."""

import json
import sys

from wpiutil.log import DataLogReader

reader = DataLogReader(sys.argv[1])
if not reader.isValid():
    print(json.dumps({"valid": False}))
    sys.exit(0)
entries = {}
out = {}
for rec in reader:
    if rec.isStart():
        d = rec.getStartData()
        entries[d.entry] = (d.name, d.type)
        out[d.name] = {"type": d.type, "metadata": d.metadata, "n": 0, "first": None,
                       "last": None, "runs": [], "min": None, "max": None}
        continue
    if rec.isControl():
        continue
    name, ty = entries[rec.getEntry()]
    if ty == "double":
        v = rec.getDouble()
    elif ty == "string":
        v = rec.getString()
    elif ty == "double[]":
        v = list(rec.getDoubleArray())
    elif ty == "boolean":
        v = rec.getBoolean()
    else:
        v = None
    o = out[name]
    o["n"] += 1
    if o["first"] is None:
        o["first"] = [rec.getTimestamp(), v]
    o["last"] = [rec.getTimestamp(), v]
    if ty == "string" and (not o["runs"] or o["runs"][-1] != v):
        o["runs"].append(v)
    if ty == "double":
        o["min"] = v if o["min"] is None else min(o["min"], v)
        o["max"] = v if o["max"] is None else max(o["max"], v)
    if ty == "double[]":
        # Element by element, NaN (not measured) left out.
        cur = o.setdefault("elem_max", [None] * len(v))
        cur.extend([None] * (len(v) - len(cur)))
        for i, x in enumerate(v):
            if x == x and (cur[i] is None or x > cur[i]):
                cur[i] = x
print(json.dumps({"valid": True, "header": reader.getExtraHeader(), "entries": out}))
