"""Headless Chromium for the tests: a small W3C WebDriver client (stdlib only) over chromedriver.

Also a Meshcat "user": :class:`MeshcatUser` speaks Meshcat's websocket protocol as the
browser's controls panel does (moves sliders, clicks buttons).
"""

from __future__ import annotations

import base64
import json
import os
import pathlib
import shutil
import socket
import struct
import subprocess
import tempfile
import time
import urllib.parse
import urllib.request

#: Headless, no network of its own, no sandbox (CI runs as root), software WebGL.
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--disable-dev-shm-usage"]


def chromium_binaries() -> tuple[str | None, str | None]:
    """Paths of chromium and chromedriver (None where missing)."""
    return shutil.which("chromium") or shutil.which("chromium-browser"), shutil.which("chromedriver")


def missing_browser_parts() -> str | None:
    """What of the headless browser is missing, as a sentence naming only the missing binaries (None when both
    chromium and chromedriver are there)."""
    chromium, chromedriver = chromium_binaries()
    missing = [name for name, path in (("chromium", chromium), ("chromedriver", chromedriver)) if path is None]
    if not missing:
        return None
    packages = " ".join(package for name, package in (("chromium", "chromium"), ("chromedriver", "chromium-driver"))
                        if name in missing)
    return f"{' and '.join(missing)} {'is' if len(missing) == 1 else 'are'} not installed here " \
           f"(apt-get install -y {packages})"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Browser:
    """One headless Chromium session (a fresh profile), driven through chromedriver."""

    def __init__(self, width: int = 1280, height: int = 720) -> None:
        missing = missing_browser_parts()
        if missing is not None:
            raise FileNotFoundError(f"the headless browser needs chromium and chromedriver: {missing}")
        chromium, chromedriver = chromium_binaries()
        self.profile = tempfile.mkdtemp(prefix="tiltrotor-chromium-")
        port = _free_port()
        self.base = f"http://127.0.0.1:{port}"
        self.driver = subprocess.Popen([chromedriver, f"--port={port}"], stdout=subprocess.DEVNULL,
                                       stderr=subprocess.DEVNULL)
        for _ in range(100):
            try:
                self._call("GET", "/status")
                break
            except OSError:
                time.sleep(0.1)
        args = [*CHROMIUM_FLAGS, f"--user-data-dir={self.profile}", f"--window-size={width},{height}"]
        caps = {"capabilities": {"alwaysMatch": {"browserName": "chrome",
                                                 "goog:chromeOptions": {"binary": chromium, "args": args}}}}
        try:
            self.session = self._call("POST", "/session", caps)["value"]["sessionId"]
        except Exception:
            self.close()
            raise

    def _call(self, method: str, path: str, body: dict | None = None) -> dict:
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(self.base + path, data=data, method=method,
                                         headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(request, timeout=120) as response:
            return json.loads(response.read())

    def _session(self, method: str, path: str, body: dict | None = None):
        return self._call(method, f"/session/{self.session}{path}", body)["value"]

    def get(self, url: str) -> None:
        self._session("POST", "/url", {"url": url})

    def run(self, script: str, *args):
        """Run JavaScript in the page (``return`` gives a value back)."""
        return self._session("POST", "/execute/sync", {"script": script, "args": list(args)})

    def wait_for(self, script: str, timeout: float = 60.0, poll: float = 0.2) -> None:
        """Wait until ``script`` returns true."""
        deadline = time.monotonic() + timeout
        while not self.run(script):
            if time.monotonic() > deadline:
                raise TimeoutError(f"the page never satisfied: {script}")
            time.sleep(poll)

    def screenshot(self, path: str | pathlib.Path) -> pathlib.Path:
        path = pathlib.Path(path)
        path.write_bytes(base64.b64decode(self._session("GET", "/screenshot")))
        return path

    def close(self) -> None:
        if getattr(self, "session", None):
            try:
                self._session("DELETE", "")
            except Exception:  # the browser may be gone already
                pass
        self.driver.terminate()
        self.driver.wait(10)
        shutil.rmtree(self.profile, ignore_errors=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class MeshcatUser:
    """Sends the messages Meshcat's controls panel sends (``msgpack`` over a websocket)."""

    def __init__(self, ws_url: str, timeout: float = 5.0) -> None:
        url = urllib.parse.urlparse(ws_url)
        self.sock = socket.create_connection((url.hostname, url.port or 80), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET {url.path or '/'} HTTP/1.1\r\nHost: {url.hostname}:{url.port}\r\n"
                           "Upgrade: websocket\r\nConnection: Upgrade\r\n"
                           f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
        reply = b""
        while b"\r\n\r\n" not in reply:
            reply += self.sock.recv(4096)
        if b" 101 " not in reply.split(b"\r\n", 1)[0]:
            raise ConnectionError(reply.split(b"\r\n", 1)[0].decode())

    def send(self, message: dict) -> None:
        import msgpack

        payload = msgpack.packb(message)
        n = len(payload)
        length = bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n)
        mask = os.urandom(4)
        self.sock.sendall(bytes([0x82]) + length + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def slider(self, name: str, value: float) -> None:
        self.send({"type": "slider", "name": name, "value": float(value)})

    def click(self, name: str) -> None:
        self.send({"type": "button", "name": name})

    def close(self) -> None:
        """Send a close frame, then close the socket."""
        try:
            self.sock.sendall(bytes([0x88, 0x80]) + os.urandom(4))
        except OSError:
            pass
        self.sock.close()
