"""Library calls and CLI runs on a CPU machine print nothing they were not asked for: no Warp
banner or module-load lines, no "could not find the CUDA driver" note, no compiler warnings."""

import os
import subprocess
import sys

import pytest


def _run(code: str, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env={**os.environ, **env})


def test_body_and_stage_objects_print_nothing():
    done = _run(
        "from splatwear.body import Body\n"
        "from splatwear.splat import Rasterizer\n"
        "body = Body()\n"
        "Rasterizer('cpu')\n"
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == "" and done.stderr == ""


def test_verbose_logging_shows_what_warp_said():
    done = _run(
        "import logging\n"
        "logging.basicConfig(level=logging.DEBUG)\n"
        "from splatwear.device import init_warp\n"
        "init_warp()\n"
    )
    assert done.returncode == 0, done.stderr
    assert "Warp" in done.stdout + done.stderr


@pytest.mark.slow
def test_layer_kernels_compile_without_warnings(tmp_path):
    """A first compile (empty kernel cache) of the k-buffer and resolver kernels, whose key
    constants once compiled to int32 −1 with clang warnings."""
    done = _run(
        "from splatwear.device import init_warp\n"
        "wp = init_warp()\n"
        "from splatwear.layers import kernels\n"
        "for m in (kernels,):\n"
        "    wp.load_module(m, device='cpu')\n",
        WARP_CACHE_PATH=str(tmp_path / "warp"),
    )
    assert done.returncode == 0, done.stderr
    assert "warning" not in (done.stdout + done.stderr).lower(), done.stdout + done.stderr


def test_commands_show_only_splatwears_log_records_unless_verbose():
    """Other packages' log records (imageio-ffmpeg relays ffmpeg's warnings through one) reach
    the terminal only with --verbose; splatwear's own INFO lines always."""
    code = (
        "import logging, sys\n"
        "from splatwear.cli import _setup_output\n"
        "_setup_output(verbose=sys.argv[1] == 'v')\n"
        "logging.getLogger('imageio_ffmpeg').warning('ffmpeg says: deprecated pixel format')\n"
        "logging.getLogger('splatwear.capture').info('our line')\n"
    )
    quiet = subprocess.run([sys.executable, "-c", code, "q"], capture_output=True, text=True, timeout=120)
    loud = subprocess.run([sys.executable, "-c", code, "v"], capture_output=True, text=True, timeout=120)
    assert "our line" in quiet.stderr and "ffmpeg says" not in quiet.stderr, quiet.stderr
    assert "our line" in loud.stderr and "ffmpeg says" in loud.stderr, loud.stderr
