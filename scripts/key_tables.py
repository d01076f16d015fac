"""Write each scene's key table into its chapter of the manual (docs/<scene>.md, between the markers
``<!-- keys: SCENE (generated ...) -->`` and ``<!-- /keys -->``), from the case schema.

    python scripts/key_tables.py          # rewrite the tables
    python scripts/key_tables.py --check  # exit 1 when a table is not current (tests/test_cli.py does this)
"""

import sys
from pathlib import Path

from fem_granular.case import scene_models
from fem_granular.case.listing import refresh

DOCS = Path(__file__).resolve().parents[1] / "docs"


def main(argv):
    models = scene_models()
    stale = []
    for scene in models:
        path = DOCS / f"{scene}.md"
        if not path.exists():
            continue
        text = path.read_text()
        new = refresh(text, models)
        if new != text:
            stale.append(path.name)
            if "--check" not in argv:
                path.write_text(new)
    if stale and "--check" in argv:
        print(f"key tables not current in {', '.join(stale)}: run python scripts/key_tables.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
