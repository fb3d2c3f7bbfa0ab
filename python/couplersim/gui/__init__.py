"""The web GUI (``couplersim gui``): a local FastAPI server with a page for pre-processing
(scenario form, component library with curve editor), runs (queue, progress, cancel) and
post-processing (speeds, force–stroke, energy balance, energy and assessment tables,
comparison). All page assets ship in ``couplersim/gui/static``; nothing is fetched from the
internet. User guide and HTTP API: docs/gui.md.

>>> from couplersim.gui import create_app            # doctest: +SKIP
>>> app = create_app("~/.couplersim/gui")            # an ASGI app (uvicorn, TestClient)  # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

DEFAULT_WORKDIR = Path("~/.couplersim/gui")


def create_app(workdir: str | Path = DEFAULT_WORKDIR, **kw: Any) -> Any:
    """The GUI application (FastAPI) on workspace ``workdir``; see :func:`couplersim.gui.server.create_app`."""
    from .server import create_app as _create

    return _create(workdir, **kw)


def serve(workdir: str | Path = DEFAULT_WORKDIR, **kw: Any) -> None:
    """Run the GUI server; see :func:`couplersim.gui.server.serve`."""
    from .server import serve as _serve

    _serve(workdir, **kw)


__all__ = ["create_app", "serve", "DEFAULT_WORKDIR"]
