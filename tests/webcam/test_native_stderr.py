"""MediaPipe's native start-up log lines are filtered from fd 2; everything else passes."""

from __future__ import annotations

import os
import sys
import threading


def test_filtered_native_stderr_drops_only_the_noise(capfd):
    from splatwear.webcam.tracker import filtered_native_stderr

    with filtered_native_stderr((b"feedback manager", b"XNNPACK")):
        os.write(2, b"W0000 inference: feedback manager requires one signature\n")
        os.write(2, b"a real error from native code\n")
        print("python's own warning", file=sys.stderr)
        other = threading.Thread(target=lambda: os.write(2, b"INFO: Created TensorFlow Lite XNNPACK delegate\nanother thread speaks\n"))
        other.start()
        other.join()
    os.write(2, b"after: unfiltered, feedback manager included\n")
    err = capfd.readouterr().err
    assert "requires one signature" not in err and "XNNPACK" not in err
    for kept in ("a real error from native code", "python's own warning", "another thread speaks", "after: unfiltered, feedback manager included"):
        assert kept in err
    assert err.index("a real error") < err.index("another thread") < err.index("after:")  # fd 2's order is kept
