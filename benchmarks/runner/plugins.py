"""Plug-ins named by a config's ``imports``: modules or ``.py`` files that register tasks/algorithms.

They are imported in the parent (before validation) and in every worker (before its trial), so a
task or algorithm registered by a plug-in exists wherever a trial runs — also on Ray nodes, as long
as the module or file is reachable there. Each one registers inside :func:`registry.plugin_context`:
its specs record it as their origin (a file with its SHA-256), it may replace built-in names only
if they are allowed explicitly, and if it fails (also by ``sys.exit``) nothing of it stays registered.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path

import registry


def import_plugins(imports: Sequence[str], base: Path | None = None, allow_override: Iterable[str] = ()) -> None:
    """Import plug-in modules (``pkg.mod``) or files (``path/to/file.py``) that register tasks/algorithms.

    ``allow_override`` names the built-in tasks/algorithms they may replace."""
    allow = tuple(allow_override)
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
            digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
            try:
                with registry.plugin_context(f"plug-in file {str(path)!r} (sha256 {digest})", allow):
                    spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[name]  # a failed plug-in must fail again next time, not look imported
                raise
        elif item not in sys.modules:
            try:
                with registry.plugin_context(f"plug-in module {item!r}", allow):
                    importlib.import_module(item)
            except BaseException:
                for mod in [m for m in sys.modules if m == item or m.startswith(item + ".")]:
                    del sys.modules[mod]
                raise


def resolve_imports(imports: Sequence[str], base: Path) -> tuple[str, ...]:
    """Plug-in file paths made absolute (relative to the config file's folder); module names unchanged."""
    out = []
    for item in imports:
        if item.endswith(".py") and not Path(item).is_absolute():
            out.append(str((base / item).resolve()))
        else:
            out.append(item)
    return tuple(out)
