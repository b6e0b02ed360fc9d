"""`Client`: the section service over HTTP with the same :class:`Section` interface as in-process sections.

Plain ``urllib`` and ``json``; one request per call, no retries. Floats travel in JSON, which the service
writes in shortest round-trip form, so numbers read here are bit for bit those the service computed.
"""

from __future__ import annotations

import json
import urllib.error
import urllib.request
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from . import _native
from ._section import Section
from .errors import (
    InputError,
    MeshError,
    ServiceError,
    StrainError,
    UnknownSectionError,
    VamflexError,
)

__all__ = ["Client"]

# Error codes of the service's 422 answers that concern a mesh or a strain state (docs/http-api.md).
_MESH_CODES = {
    "empty_mesh", "invalid_node_count", "node_index_out_of_range", "repeated_node", "unused_node",
    "inverted_element", "disconnected_mesh", "unknown_material", "non_finite_coordinate",
    "non_finite_angle", "invalid_material", "mesh_too_large",
}
_STRAIN_CODES = {"not_finite", "strain_out_of_range", "wrong_length", "strains_or_forces", "batch_too_large"}


class _Remote:
    """The backend of a remote section: the routes under ``/v1/sections/{id}``."""

    def __init__(self, client: "Client", section_id: str, request: Optional[bytes] = None) -> None:
        self._client = client
        self.id = section_id
        # The request that made the section, if this client posted it: posted again when a replica that
        # never saw the id answers 404 (a proxy moved the section after its replica died).
        self._request_body = request

    def _ask(self, method: str, path: str, body: Any = None) -> Any:
        try:
            return self._client._request(method, path, body, self.id)
        except UnknownSectionError:
            if self._request_body is None:
                raise
            self._client._request("POST", "/v1/sections", self._request_body, self.id)
            return self._client._request(method, path, body, self.id)

    def stiffness(
        self,
        strains: np.ndarray,
        model: str,
        outputs: List[str],
        out_forces: Optional[np.ndarray] = None,
        out_tangent: Optional[np.ndarray] = None,
        out_secant: Optional[np.ndarray] = None,
    ) -> Tuple[Optional[np.ndarray], ...]:
        n = strains.shape[0]
        bad = np.argwhere(~np.isfinite(strains))
        if bad.size:
            # JSON has no NaN or infinity: name the component as the service would.
            i, k = (int(x) for x in bad[0])
            raise StrainError(
                f"strain component is not a finite number ({strains[i, k]})", "not_finite", f"strains[{i}][{k}]"
            )
        answer = self._ask(
            "POST",
            f"/v1/sections/{self.id}/stiffness",
            {"model": model, "strains": strains.tolist(), "outputs": outputs},
        )
        results = answer["results"]
        targets = {"forces": out_forces, "tangent": out_tangent, "secant": out_secant}
        out: List[Optional[np.ndarray]] = []
        for name, shape in (("forces", (n, 6)), ("tangent", (n, 6, 6)), ("secant", (n, 6, 6))):
            if name in outputs:
                a = np.array([r[name] for r in results], dtype=np.float64).reshape(shape)
                # The answer is parsed into a new array either way; an `out=` array gets a copy of it.
                if targets[name] is not None:
                    np.copyto(targets[name], a)
                    a = targets[name]
                out.append(a)
            else:
                out.append(None)
        return tuple(out)

    def law_json(self) -> str:
        return json.dumps(self._ask("GET", f"/v1/sections/{self.id}/law"))

    def recover_json(self, body: str) -> str:
        return json.dumps(self._ask("POST", f"/v1/sections/{self.id}/recover", json.loads(body)))


class Client:
    """A section service at ``url`` (``http://host:port``), with an optional bearer ``token``.

    ``client.analyze(mesh)`` and ``client.section(id)`` return :class:`Section` objects whose ``stiffness``,
    ``law`` and ``recover`` ask the service. Errors: 400/413/422 raise :class:`InputError` (a
    :class:`MeshError` or :class:`StrainError` by code) with the service's ``field`` and ``status``; 404
    :class:`UnknownSectionError`; anything else, or no connection, :class:`ServiceError`.
    """

    def __init__(self, url: str, token: Optional[str] = None, timeout: float = 600.0) -> None:
        self.url = url.rstrip("/")
        self.token = token
        self.timeout = timeout

    def __repr__(self) -> str:
        return f"Client({self.url!r})"

    def _request(self, method: str, path: str, body: Any = None, section_id: Optional[str] = None) -> Any:
        """``body``: a JSON-able value, or its encoding already made (bytes)."""
        if body is None or isinstance(body, bytes):
            data = body
        else:
            data = json.dumps(body, allow_nan=False).encode()
        req = urllib.request.Request(self.url + path, data=data, method=method)
        req.add_header("Accept", "application/json")
        if section_id is not None:
            # the routing key of a proxy in front of several replicas (docs/scale-out.md)
            req.add_header("X-Section-Id", section_id)
        if data is not None:
            req.add_header("Content-Type", "application/json")
        if self.token is not None:
            req.add_header("Authorization", f"Bearer {self.token}")
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as resp:
                return json.loads(resp.read())
        except urllib.error.HTTPError as e:
            raise self._error(e.code, e.read()) from None
        except (urllib.error.URLError, OSError) as e:
            raise ServiceError(f"{self.url}: {e}", "unreachable") from None

    @staticmethod
    def _error(status: int, raw: bytes) -> VamflexError:
        try:
            info = json.loads(raw)["error"]
            code, message, field = info.get("code"), info.get("message", ""), info.get("field")
        except (ValueError, KeyError, TypeError):
            code, message, field = None, raw.decode(errors="replace"), None
        if status == 404:
            return UnknownSectionError(message, code, field, status)
        if status in (400, 413, 422):
            cls = MeshError if code in _MESH_CODES else StrainError if code in _STRAIN_CODES else InputError
            return cls(message, code, field, status)
        return ServiceError(message, code, field, status)

    def health(self) -> Dict[str, Any]:
        """``GET /healthz``: ``{"status", "solver_version", "analyses_in_flight"}``."""
        return self._request("GET", "/healthz")

    def analyze(self, mesh: Any, **options: Any) -> Section:
        """``POST /v1/sections``: analyse (or find in the service's cache) ``mesh`` — a :class:`vamflex.Mesh`,
        a dict in the Mesh JSON form or its JSON text. ``options`` as in :func:`vamflex.analyze`."""
        if isinstance(mesh, _native.Mesh):
            mesh = json.loads(mesh.to_json())
        elif isinstance(mesh, str):
            mesh = json.loads(mesh)
        # encoded once: for the routing key, the request, and a repeat to a replica that never saw it
        body = json.dumps({"mesh": mesh, "options": dict(options)}, allow_nan=False)
        route = _native.section_id(body)
        body = body.encode()
        answer = self._request("POST", "/v1/sections", body, route)
        return Section(_Remote(self, answer["section_id"], body), answer["properties"], answer["section_id"])

    def section(self, section_id: str) -> Section:
        """``GET /v1/sections/{id}``: a section the service already knows."""
        answer = self._request("GET", f"/v1/sections/{section_id}", None, section_id)
        return Section(_Remote(self, answer["section_id"]), answer["properties"], answer["section_id"])
