"""Independent check of metrograph's data with rdflib and pySHACL.

Usage: pyshacl_summary.py DATA.nq SHAPES.ttl FILE.ttl...
Prints one JSON object: whether the union of DATA's graphs conforms to
SHAPES under pySHACL, the focus nodes of its violations, and the triple
count rdflib parses from each FILE.
"""
import json
import sys

import rdflib
from pyshacl import validate


def main() -> None:
    data_path, shapes_path, *files = sys.argv[1:]
    dataset = rdflib.Dataset()
    dataset.parse(data_path, format="nquads")
    union = rdflib.Graph()
    for s, p, o, _g in dataset.quads((None, None, None, None)):
        union.add((s, p, o))
    shapes = rdflib.Graph().parse(shapes_path, format="turtle")
    conforms, report, _text = validate(union, shacl_graph=shapes, inference="none", advanced=False, allow_warnings=True)
    sh = rdflib.Namespace("http://www.w3.org/ns/shacl#")
    focus = sorted({str(f) for f in report.objects(None, sh.focusNode)})
    counts = {f: len(rdflib.Graph().parse(f, format="turtle")) for f in files}
    print(json.dumps({"conforms": bool(conforms), "focus": focus, "triples": counts}))


if __name__ == "__main__":
    main()
