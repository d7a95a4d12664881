"""Writing a design's parameter values into a ``mountopt.system/1`` document.

The paths are models.layout's (``mounts.LHM.k0[2]``, ``powertrain.inertia[0][1]``,
``effects[0].scale``); a study's design variables and the design system-file export use them.
"""

from __future__ import annotations

import re
from typing import Any

_PART = re.compile(r"([^.\[\]]+)((?:\[\d+\])*)")


class DesignPathError(ValueError):
    """A design-variable path that does not lead to a number of the system document."""


def _child(node: Any, key: str, path: str) -> Any:
    """A dict's field, or the list item of that ``name`` (``mounts.LHM``)."""
    if isinstance(node, dict) and key in node:
        return node[key]
    if isinstance(node, list):
        for item in node:
            if isinstance(item, dict) and item.get("name") == key:
                return item
    raise DesignPathError(f"{path}: no {key!r} in the system document")


def set_path(document: dict[str, Any], path: str, value: float) -> None:
    """Write ``value`` at a parameter path (models.layout's: ``mounts.LHM.k0[2]``,
    ``powertrain.inertia[0][1]``, ``effects[0].scale``) of a system document, in place.

    List items are found by ``name`` (or by index in brackets); an inertia entry is written
    to both symmetric places, as the layout has one path for both.
    """
    parts = path.split(".")
    node: Any = document
    for n, part in enumerate(parts):
        m = _PART.fullmatch(part)
        if m is None:
            raise DesignPathError(f"{path}: cannot read the part {part!r}")
        key, indices = m[1], [int(i) for i in re.findall(r"\d+", m[2])]
        last = n == len(parts) - 1
        if last and not indices:
            parent = node if isinstance(node, dict) else None
            if parent is None or not isinstance(parent.get(key), (int, float)):
                raise DesignPathError(f"{path}: {key!r} is not a number of the system document")
            parent[key] = value
            return
        node = _child(node, key, path)
        if last and key == "inertia" and len(indices) == 2:
            a, b = indices
            node[a][b] = node[b][a] = value
            return
        for j, i in enumerate(indices):
            if not isinstance(node, list) or i >= len(node):
                raise DesignPathError(f"{path}: no item [{i}] in {key!r}")
            if last and j == len(indices) - 1:
                if not isinstance(node[i], (int, float)):
                    raise DesignPathError(f"{path}: not a number of the system document")
                node[i] = value
                return
            node = node[i]
    raise DesignPathError(f"{path}: empty path")
