"""Native libraries' stderr lines (MediaPipe, COLMAP, OpenCV) are silenced unless --verbose;
Python's own stderr lines always pass."""

from __future__ import annotations

import logging
import os
import sys
import threading


def test_quiet_native_output_silences_fd2_only(capfd):
    from splatwear.console import quiet_native_output

    with quiet_native_output():
        os.write(2, b"W0000 inference: feedback manager requires one signature\n")
        print("python's own line", file=sys.stderr)
        other = threading.Thread(target=lambda: os.write(2, b"INFO: Created TensorFlow Lite XNNPACK delegate\n"))
        other.start()
        other.join()
        with quiet_native_output():  # nested: fd 2 stays silenced until the outer block ends
            os.write(2, b"I20261225 bundle_adjustment.cc:46] === Global bundle adjustment ===\n")
        os.write(2, b"still inside the outer block\n")
    os.write(2, b"after: native lines pass again\n")
    err = capfd.readouterr().err
    assert "feedback manager" not in err and "XNNPACK" not in err and "bundle adjustment" not in err and "still inside" not in err
    assert "python's own line" in err and "after: native lines pass again" in err


def test_verbose_shows_native_output(capfd):
    from splatwear.console import quiet_native_output

    logger = logging.getLogger("splatwear")
    level = logger.level
    logger.setLevel(logging.DEBUG)
    try:
        with quiet_native_output():
            os.write(2, b"a native line\n")
    finally:
        logger.setLevel(level)
    assert "a native line" in capfd.readouterr().err


def test_a_stream_taken_inside_the_block_still_writes_after_it(capfd):
    """A progress bar made inside the block holds the stand-in ``sys.stderr``; it must not be
    closed under the bar when fd 2 is restored."""
    from splatwear.console import quiet_native_output

    with quiet_native_output():
        held = sys.stderr
    held.write("a bar's last line\n")
    held.flush()
    assert "a bar's last line" in capfd.readouterr().err
