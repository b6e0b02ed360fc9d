"""`vamflex.Client` against a real `section-service serve` process: the same `Section` interface, the same
numbers as in-process (bit for bit: the service writes shortest round-trip floats), errors with fields."""

from __future__ import annotations

import json

import numpy as np
import pytest

import vamflex
from conftest import Service
from test_section import MATRICES, seed_states


@pytest.fixture(scope="module")
def remote(service, seed_mesh_file):
    client = vamflex.Client(service.url)
    return client.analyze(vamflex.read_mesh(seed_mesh_file))


def test_health(service):
    h = vamflex.Client(service.url).health()
    assert h["status"] == "ok" and h["solver_version"] == vamflex.SOLVER_VERSION


def test_remote_section_is_the_local_one(remote, seed_section, service):
    assert remote.remote and not seed_section.remote
    assert remote.id == seed_section.id
    for name in MATRICES:
        assert np.array_equal(getattr(remote, name), getattr(seed_section, name)), name
    assert remote.properties == seed_section.properties
    again = vamflex.Client(service.url).section(remote.id)
    assert np.array_equal(again.mass_matrix, seed_section.mass_matrix)


@pytest.mark.parametrize("model", ["linear", "trapeze"])
def test_remote_stiffness_is_the_local_one(remote, seed_section, model):
    e = seed_states(40)
    for a, b in zip(remote.stiffness(e, model=model), seed_section.stiffness(e, model=model)):
        assert a.shape == b.shape and a.dtype == np.float64
        assert np.array_equal(a, b)
    one = remote.stiffness(e[5], model=model, outputs="tangent")
    assert one.shape == (6, 6) and np.array_equal(one, seed_section.stiffness(e[5], model=model, outputs="tangent"))
    # `out=` through the service: the parsed answer lands in the caller's arrays.
    out = (np.full((40, 6, 6), np.nan), np.full((40, 6), np.nan))
    got = remote.stiffness(e, model=model, outputs=("secant", "forces"), out=out)
    assert got[0] is out[0] and got[1] is out[1]
    assert np.array_equal(out[0], seed_section.stiffness(e, model=model, outputs="secant"))
    assert np.array_equal(out[1], seed_section.stiffness(e, model=model, outputs="forces"))


def test_remote_law_and_recovery_are_the_local_ones(remote, seed_section):
    a, b = remote.law(), seed_section.law()
    assert a.keys() == b.keys() and a["trapeze"].keys() == b["trapeze"].keys()
    for k, v in b["trapeze"].items():
        assert np.array_equal(a["trapeze"][k], v), k
    e = seed_states(3)[2]
    ra, rb = remote.recover(strains=e), seed_section.recover(strains=e)
    for k, v in rb.gauss.items():
        assert np.array_equal(ra.gauss[k], v), k
    assert np.array_equal(ra.nodes["stress_material"], rb.nodes["stress_material"])


def test_remote_errors_carry_field_and_status(service, seed_mesh_file, remote):
    client = vamflex.Client(service.url)
    mesh = json.loads(seed_mesh_file.read_text())
    mesh["elements"][7]["nodes"][2] = 10_000
    with pytest.raises(vamflex.MeshError) as err:
        client.analyze(mesh)
    assert isinstance(err.value, ValueError)
    assert (err.value.status, err.value.field, err.value.code) == (422, "mesh.elements[7].nodes[2]", "node_index_out_of_range")
    e = seed_states(6)
    e[4, 4] = 50.0
    with pytest.raises(vamflex.StrainError) as err:
        remote.stiffness(e)
    assert (err.value.status, err.value.field) == (422, "strains[4][4]")
    e[4, 4] = np.nan
    with pytest.raises(vamflex.StrainError) as err:
        remote.stiffness(e)
    assert err.value.field == "strains[4][4]"
    with pytest.raises(vamflex.UnknownSectionError) as err:
        client.section("0" * 64)
    assert err.value.status == 404
    with pytest.raises(vamflex.ServiceError) as err:
        vamflex.Client("http://127.0.0.1:9").health()
    assert err.value.code == "unreachable"


def test_token(tmp_path, seed_mesh_file):
    tokens = tmp_path / "tokens"
    tokens.write_text("s3cret-token\n")
    (tmp_path / "cache").mkdir()
    s = Service(tmp_path / "cache", token_file=tokens)
    try:
        # /healthz is the open liveness probe; everything else needs the token (docs/http-api.md).
        assert vamflex.Client(s.url).health()["status"] == "ok"
        with pytest.raises(vamflex.ServiceError) as err:
            vamflex.Client(s.url).analyze(vamflex.read_mesh(seed_mesh_file))
        assert (err.value.status, err.value.code) == (401, "unauthorized")
        section = vamflex.Client(s.url, token="s3cret-token").analyze(vamflex.read_mesh(seed_mesh_file))
        assert section.stiffness(np.zeros(6), outputs="forces").shape == (6,)
    finally:
        s.stop()


class _RecordingProxy:
    """A loopback HTTP proxy in front of a service: forwards every request to ``self.upstream`` and records
    (method, path, X-Section-Id) — the routing key a consistent-hashing proxy would hash on."""

    def __init__(self, upstream: str) -> None:
        import http.server
        import threading
        import urllib.error
        import urllib.request

        self.upstream = upstream
        self.seen: list = []
        proxy = self

        class Handler(http.server.BaseHTTPRequestHandler):
            def log_message(self, *args):  # quiet
                pass

            def _forward(self):
                n = int(self.headers.get("Content-Length") or 0)
                body = self.rfile.read(n) if n else None
                proxy.seen.append((self.command, self.path, self.headers.get("X-Section-Id")))
                req = urllib.request.Request(proxy.upstream + self.path, data=body, method=self.command)
                for k in ("Content-Type", "Accept"):
                    if self.headers.get(k):
                        req.add_header(k, self.headers[k])
                try:
                    with urllib.request.urlopen(req, timeout=60) as r:
                        status, data = r.status, r.read()
                except urllib.error.HTTPError as e:
                    status, data = e.code, e.read()
                self.send_response(status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            do_GET = _forward
            do_POST = _forward

        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}"
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


def test_every_section_request_carries_its_id_and_a_new_replica_gets_the_mesh_again(
    service, seed_mesh_file, seed_section, tmp_path
):
    proxy = _RecordingProxy(service.url)
    other = None
    try:
        remote = vamflex.Client(proxy.url).analyze(vamflex.read_mesh(seed_mesh_file))
        e = seed_states(8)
        before = remote.stiffness(e, model="linear")
        remote.law()
        vamflex.Client(proxy.url).section(remote.id)
        # the id sent with the first POST is computed client-side, and equals the service's
        assert proxy.seen[0][:2] == ("POST", "/v1/sections")
        assert all(key == remote.id for _, _, key in proxy.seen), proxy.seen
        assert len(proxy.seen) >= 4
        # a replica that never saw the section (a new process with an empty cache) takes over
        other = Service(tmp_path / "replica-cache")
        proxy.upstream = other.url
        proxy.seen.clear()
        after = remote.stiffness(e, model="linear")
        for a, b in zip(before, after):
            if a is not None:
                assert np.array_equal(a, b)
        assert [m for m, _, _ in proxy.seen] == ["POST", "POST", "POST"], proxy.seen
        assert proxy.seen[1][1] == "/v1/sections", "the mesh is posted again after the 404"
        assert all(key == remote.id for _, _, key in proxy.seen)
    finally:
        proxy.close()
        if other is not None:
            other.stop()
