#!/usr/bin/env python3
"""Assemble the viewer page exactly as the Rust side does: read
viewer/template.html and replace the literal placeholders with viewer.css,
viewer.js (followed by viewer-chain.js) and the plan JSON, the JSON with every "<" escaped as "\\u003c" (the
same character inside a JSON string, the only place JSON has one), so neither
"</script>" nor "<!--" can end or bend its script element.

    python3 make_page.py PLAN.json OUT.html
    python3 make_page.py --no-plan OUT.html      (placeholder left in: error page)
"""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
VIEWER = os.path.join(HERE, "..", "..", "crates", "handplan-cli", "viewer")
PLACEHOLDERS = ("/*HANDPLAN_CSS*/", "/*HANDPLAN_JS*/", "/*HANDPLAN_PLAN_JSON*/")


def read(name):
    with open(os.path.join(VIEWER, name), encoding="utf-8") as f:
        return f.read()


def escape_json(text):
    """The plan JSON as the Rust side embeds it: every "<" as "\\u003c"."""
    return text.replace("<", "\\u003c")


def main():
    args = sys.argv[1:]
    if len(args) != 2:
        sys.exit(__doc__)
    template, css = read("template.html"), read("viewer.css")
    # The chain plans' viewer follows the first in the same script element, as in view.rs.
    js = read("viewer.js") + "\n" + read("viewer-chain.js")
    for p in PLACEHOLDERS:
        if template.count(p) != 1:
            sys.exit(f"template.html must contain {p} exactly once")
        # A placeholder inside the inlined files would be replaced too (order
        # dependent), so they must never contain one.
        for name, text in (("viewer.css", css), ("viewer.js and viewer-chain.js", js)):
            if p in text:
                sys.exit(f"{name} must not contain the placeholder {p}")
    if "</style" in css.lower():
        sys.exit("viewer.css must not contain </style")
    # Inside a script element "<!--" followed by "<script" changes where the
    # browser ends it, as "</script" does at once.
    for bad in ("</script", "<!--", "<script"):
        if bad in js.lower():
            sys.exit(f"viewer.js and viewer-chain.js must not contain {bad}")

    page = template.replace("/*HANDPLAN_CSS*/", css).replace("/*HANDPLAN_JS*/", js)
    if args[0] != "--no-plan":
        with open(args[0], encoding="utf-8") as f:
            plan = f.read()
        page = page.replace("/*HANDPLAN_PLAN_JSON*/", escape_json(plan))
    with open(args[1], "w", encoding="utf-8") as f:
        f.write(page)


if __name__ == "__main__":
    main()
