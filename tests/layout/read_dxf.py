#!/usr/bin/env python3
"""Reads a DXF with ezdxf and prints what test_render.cpp checks, as JSON.

Usage: read_dxf.py FILE.dxf
Prints {"ok", "dxfversion", "insunits", "measurement", "layers": {name: aci colour},
"polylines": {layer: {"closed", "open", "vertices"}}, "other_entities": {type: count},
"audit_errors": [...], "audit_fixes": n}. Exit code 0 when the file could be read at all.
"""
import json
import sys


def main() -> int:
    import ezdxf

    path = sys.argv[1]
    out = {"ok": False}
    try:
        doc = ezdxf.readfile(path)  # the strict reader: structure errors raise
    except Exception as e:  # noqa: BLE001 - report any failure as JSON
        out["error"] = f"{type(e).__name__}: {e}"
        print(json.dumps(out))
        return 1
    auditor = doc.audit()
    out["ok"] = True
    out["dxfversion"] = doc.dxfversion
    out["insunits"] = doc.header.get("$INSUNITS")
    out["measurement"] = doc.header.get("$MEASUREMENT")
    out["layers"] = {layer.dxf.name: layer.dxf.color for layer in doc.layers}
    polylines = {}
    other = {}
    for e in doc.modelspace():
        kind = e.dxftype()
        if kind in ("LWPOLYLINE", "POLYLINE"):
            entry = polylines.setdefault(e.dxf.layer, {"closed": 0, "open": 0, "vertices": 0})
            entry["closed" if e.closed else "open"] += 1
            entry["vertices"] += len(e) if kind == "LWPOLYLINE" else len(list(e.vertices))
        else:
            other[kind] = other.get(kind, 0) + 1
    out["polylines"] = polylines
    out["other_entities"] = other
    out["audit_errors"] = [f"{err.code}: {err.message}" for err in auditor.errors]
    out["audit_fixes"] = len(auditor.fixes)
    out["audit_fix_messages"] = [f"{f.code}: {f.message}" for f in auditor.fixes][:20]
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
