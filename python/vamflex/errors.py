"""The exceptions of vamflex.

Every error the package raises on purpose is a :class:`VamflexError`. Bad input is an
:class:`InputError`, which is also a :class:`ValueError`, so ``except ValueError`` keeps working in code
that does not know vamflex. Each carries

- ``code``: a machine-readable snake_case code (the ``code`` of the HTTP error envelope, e.g.
  ``node_index_out_of_range``, ``strain_out_of_range``);
- ``field``: the path of the offending input value, as the CLI and the HTTP service name it
  (``elements[3].nodes[2]``, ``strains[7][4]``, ``bodies[1].section.mass``), or ``None``;
- ``status``: the HTTP status when the error came from a service (:class:`vamflex.Client`), else ``None``.
"""

from __future__ import annotations

from typing import Optional

__all__ = [
    "VamflexError",
    "InputError",
    "MeshError",
    "StrainError",
    "SceneError",
    "ComputationError",
    "RunError",
    "UnknownSectionError",
    "ServiceError",
]


class VamflexError(Exception):
    """Base class of every vamflex error."""

    def __init__(
        self,
        message: str,
        code: Optional[str] = None,
        field: Optional[str] = None,
        status: Optional[int] = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.code = code
        self.field = field
        self.status = status

    def __str__(self) -> str:
        where = f"{self.field}: " if self.field else ""
        what = f" ({self.code})" if self.code else ""
        return f"{where}{self.message}{what}"


class InputError(VamflexError, ValueError):
    """Bad input: an argument, an option or a document that does not parse or validate."""


class MeshError(InputError):
    """A mesh, a material or a mesh generator's parameter is invalid."""


class StrainError(InputError):
    """A strain or force state is invalid (not finite, beyond the moderate-strain range, wrong length)."""


class SceneError(InputError):
    """A scene does not parse or validate, or a section it names is invalid."""


class ComputationError(VamflexError):
    """The computation failed on valid input (no field to blame)."""


class RunError(VamflexError):
    """A run started and stopped (Newton divergence, step collapse, a section source that failed).

    ``run`` holds the partial :class:`vamflex.Run` when the integration stopped part-way, else ``None``.
    """

    run = None


class UnknownSectionError(VamflexError, LookupError):
    """The service does not know the section id."""


class ServiceError(VamflexError):
    """The service answered with an error that is not bad input (401, 405, 5xx), or could not be reached."""
