"""The packaged biped's model, by its former name: ``gzmp.models.biped12()`` is
``gzmp.robots.biped12().model`` without the sole-centre frames — the URDF as loaded — and
``biped12_path()`` its file. Robots live in :mod:`gzmp.robots`.

>>> from gzmp.models import biped12_path
>>> biped12_path().name
'biped12.urdf'
"""

from __future__ import annotations

import pathlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from gzmp import Model

__all__ = ["biped12", "biped12_path"]


def biped12_path() -> pathlib.Path:
    """Path of the bundled ``biped12.urdf`` (a real file on disk, also inside a wheel)."""
    from gzmp import robots

    return robots.packaged(robots.PAPER_ROBOT)[0].urdf_path()


def biped12(floating_base: bool = True) -> Model:
    """Load ``biped12`` as a :class:`gzmp.Model` (root ``pelvis``; free-flyer when floating)."""
    import gzmp  # lazy: keeps ``gzmp.models`` importable without loading the extension

    return gzmp.Model.from_urdf(biped12_path(), floating_base=floating_base)
