"""Plug-ins named by a config's ``imports``: modules or ``.py`` files that register tasks/algorithms.

They are imported in the parent (before validation) and in every worker (before its trial), so a
task or algorithm registered by a plug-in exists wherever a trial runs — also on Ray nodes, as long
as the module or file is reachable there.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path


def import_plugins(imports: Sequence[str], base: Path | None = None) -> None:
    """Import plug-in modules (``pkg.mod``) or files (``path/to/file.py``) that register tasks/algorithms."""
    for item in imports:
        if item.endswith(".py"):
            path = Path(item)
            if not path.is_absolute() and base is not None:
                path = base / path
            path = path.resolve()
            name = "pszoo_plugin_" + hashlib.sha1(str(path).encode()).hexdigest()[:12]
            if name in sys.modules:
                continue
            spec = importlib.util.spec_from_file_location(name, path)
            if spec is None or spec.loader is None or not path.exists():
                raise ImportError(f"plug-in file {str(path)!r} not found")
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            try:
                spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[name]  # a failed plug-in must fail again next time, not look imported
                raise
        else:
            importlib.import_module(item)


def resolve_imports(imports: Sequence[str], base: Path) -> tuple[str, ...]:
    """Plug-in file paths made absolute (relative to the config file's folder); module names unchanged."""
    out = []
    for item in imports:
        if item.endswith(".py") and not Path(item).is_absolute():
            out.append(str((base / item).resolve()))
        else:
            out.append(item)
    return tuple(out)
