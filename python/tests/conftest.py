"""Shared fixtures: the two programs of the workspace (the references the package is compared with), the
seed square mesh, and a section service process on a free loopback port."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import time
import urllib.request
from pathlib import Path

import pytest

import vamflex

ROOT = Path(__file__).resolve().parents[2]

# The seed's four-bar bar-1 section: a 0.26833 m square, E = 555.55556e6 Pa, ν = −0.28, ρ = 44.44444 kg/m³.
SIDE = 0.26833
SEED_MATERIAL = {"kind": "isotropic", "E": 555.55556e6, "nu": -0.28, "rho": 44.44444}


def binary(name: str) -> Path:
    """A workspace binary: `$VAMFLEX_BIN_DIR/NAME`, else the debug build of the target dir (`.ci/run`
    builds both programs before pytest)."""
    base = os.environ.get("VAMFLEX_BIN_DIR")
    if base is None:
        base = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "debug"
    path = Path(base) / name
    if not path.exists():
        pytest.fail(f"{path} is missing: build it with `cargo build -p {name}` (or set VAMFLEX_BIN_DIR)")
    return path


def run_cli(name: str, *args: str, cwd: Path | None = None, check: bool = True) -> subprocess.CompletedProcess:
    p = subprocess.run([str(binary(name)), *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=600)
    if check and p.returncode != 0:
        raise AssertionError(f"{name} {' '.join(map(str, args))} exited {p.returncode}: {p.stderr}")
    return p


@pytest.fixture(scope="session")
def seed_mesh_file(tmp_path_factory) -> Path:
    """The seed square, 10x10 Q8, written by the CLI's own generator."""
    path = tmp_path_factory.mktemp("seed") / "bar1.json"
    run_cli(
        "section-service", "mesh", "rectangle", "--width", SIDE, "--height", SIDE, "--nx", 10, "--ny", 10,
        "--kind", "quad8", "--E", "555.55556e6", "--nu", "-0.28", "--rho", "44.44444", "--out", path,
    )
    return path


@pytest.fixture(scope="session")
def seed_section(seed_mesh_file):
    return vamflex.analyze(vamflex.read_mesh(seed_mesh_file))


@pytest.fixture(scope="session")
def cli_analysis(seed_mesh_file) -> dict:
    """`section-service analyze` of the seed mesh, as parsed JSON."""
    return json.loads(run_cli("section-service", "analyze", seed_mesh_file, "--compact").stdout)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Service:
    """A `section-service serve` process on loopback with its own cache folder."""

    def __init__(self, cache: Path, token_file: Path | None = None) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        args = [str(binary("section-service")), "serve", "--addr", f"127.0.0.1:{self.port}", "--cache-dir", str(cache)]
        if token_file is not None:
            args += ["--token-file", str(token_file)]
        self.log = open(cache.parent / f"service-{self.port}.log", "w")
        self.proc = subprocess.Popen(args, stdout=self.log, stderr=subprocess.STDOUT)
        headers = {}
        if token_file is not None:
            headers["Authorization"] = "Bearer " + token_file.read_text().split()[0]
        deadline = time.monotonic() + 60
        while True:
            try:
                req = urllib.request.Request(self.url + "/healthz", headers=headers)
                with urllib.request.urlopen(req, timeout=2):
                    return
            except OSError:
                if self.proc.poll() is not None or time.monotonic() > deadline:
                    self.stop()
                    raise RuntimeError(f"section-service did not start (see {self.log.name})")
                time.sleep(0.1)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()


@pytest.fixture(scope="session")
def service(tmp_path_factory):
    root = tmp_path_factory.mktemp("service")
    s = Service(root / "cache")
    yield s
    s.stop()
