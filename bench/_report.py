"""The JSON tail every benchmark prints: the results as JSON after the readable table,
and the same text written to ``--json PATH`` when given."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Optional


def emit_json(out: dict, path: Optional[Path]) -> str:
    """Print ``out`` as indented JSON under a ``JSON:`` line; also write it to ``path``."""
    text = json.dumps(out, indent=1, default=float)
    print("\nJSON:\n" + text)
    if path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return text
