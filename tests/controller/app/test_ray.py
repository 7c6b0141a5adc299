"""--ray: generation and closed-loop episodes on a Ray cluster equal the local runs.

The test starts its own local Ray head (`ray start --head`) and stops it at the end.
"""

import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("ray")

from controller.app.episodes import SourceSpec, episode_tasks, run_tasks  # noqa: E402
from sim.distributed import DistributedError, ray_map  # noqa: E402
from sim.generate import generate  # noqa: E402


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    ray_bin = Path(sys.executable).with_name("ray")
    if not ray_bin.exists():
        pytest.skip("the ray command is not installed next to this Python")
    port = _free_port()
    tmp = tmp_path_factory.mktemp("ray")
    start = subprocess.run(
        [str(ray_bin), "start", "--head", f"--port={port}", "--num-cpus=2",
         "--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={tmp}"],
        capture_output=True, text=True, timeout=180)
    assert start.returncode == 0, start.stderr[-2000:]
    yield f"127.0.0.1:{port}"
    import ray

    if ray.is_initialized():
        ray.shutdown()
    subprocess.run([str(ray_bin), "stop", "--force"], capture_output=True, timeout=120)


@pytest.mark.slow
def test_generate_on_ray_equals_local(cluster, tmp_path):
    generate("A", 4, 31, tmp_path / "local", workers=1, progress=False)
    generate("A", 4, 31, tmp_path / "ray", progress=False, ray_address=cluster)  # 2 workers
    for sub in ("labels.csv", "manifest.json", "images/000003.png", "masks/000002.png"):
        assert (tmp_path / "local" / sub).read_bytes() == (tmp_path / "ray" / sub).read_bytes()
    shutil.rmtree(tmp_path)


@pytest.mark.slow
def test_episodes_on_ray_equal_local(cluster):
    tasks = episode_tasks(1, 100, SourceSpec("oracle"), keep_steps=True)
    local = run_tasks(tasks, workers=1, progress=False)
    remote = run_tasks(tasks, progress=False, ray_address=cluster)
    drop = ("wall_s", "realtime_factor")
    for (r1, s1), (r2, s2) in zip(local, remote, strict=True):
        assert {k: v for k, v in r1.items() if k not in drop} == \
            {k: v for k, v in r2.items() if k not in drop}
        assert s1 == s2


def test_unreachable_cluster_is_one_clear_error():
    import ray

    if ray.is_initialized():
        ray.shutdown()
    with pytest.raises(DistributedError, match="cannot reach the Ray cluster"):
        list(ray_map(abs, [1], f"127.0.0.1:{_free_port()}"))
