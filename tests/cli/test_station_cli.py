"""``uavpatrol station`` as a user starts it: --port 0 prints the port it really listens on,
and a busy port is one line on stderr."""

import socket
import subprocess
import sys
import urllib.request

import pytest

COMMAND = [sys.executable, "-m", "uavpatrol.cli.main", "station"]


def test_a_busy_port_is_a_one_line_error_before_anything_is_drawn():
    with socket.create_server(("127.0.0.1", 0)) as holder:
        port = holder.getsockname()[1]
        result = subprocess.run([*COMMAND, "--port", str(port)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr == (f"uavpatrol: error: cannot listen on 127.0.0.1:{port} (Address already in use); "
                             "pick another --port or stop what holds it\n")


@pytest.mark.slow
def test_port_zero_prints_the_port_the_page_is_served_on():
    process = subprocess.Popen([*COMMAND, "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = process.stdout.readline()
        assert line.startswith("ground station on http://127.0.0.1:") and line.endswith("/\n")
        port = int(line.rsplit(":", 1)[1].rstrip("/\n"))
        assert port != 0
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=30) as response:
            assert response.status == 200 and b"<html" in response.read().lower()
    finally:
        process.terminate()
        process.wait(timeout=30)


def test_the_page_offers_the_shipped_model_unless_models_are_given():
    from uavpatrol.cli.station import offered_models
    from uavpatrol.models.shipped import DEFAULT_MODEL

    assert offered_models(None) == ("oracle", str(DEFAULT_MODEL))
    assert offered_models(["a.onnx", "runs/b"]) == ("oracle", "a.onnx", "runs/b")
