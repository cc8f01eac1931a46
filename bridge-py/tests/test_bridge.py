"""Tests for crawler_bridge.py.

The bridge runs as a subprocess (exactly as on the Yun) against a pseudo-terminal pair:
the bridge opens the slave side through a symlink (so a test can "replace the device"),
and a fake microcontroller thread in the test answers on the master side.

Fake microcontroller commands (one reply line each unless noted):
  PING -> PONG              ECHO <x> -> <x>           SLOW <x> -> (delay) LATE <x>
  GARBAGE -> bytes 0xff...  LONG -> 300 'X'           SPLIT -> PONG sent in two chunks
  TWO -> two lines          SILENT -> no reply        VANISH -> closes the pty master
"""

import glob
import os
import random
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import tty

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
BRIDGE = os.path.join(os.path.dirname(HERE), "crawler_bridge.py")
sys.path.insert(0, os.path.dirname(HERE))

import crawler_bridge as cb  # noqa: E402  (unit tests of the pure helpers)

WAIT_S = 5.0  # generous upper bound for anything that is polled
REPLY_TIMEOUT_S = 0.3  # the bridge's --timeout-s in these tests
SLOW_DELAY_S = 0.6  # how long SLOW takes: well past the reply timeout


def wait_for(predicate, timeout=WAIT_S, what="condition"):
    """Poll ``predicate`` until it is true; fail the test after ``timeout`` seconds."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return
        time.sleep(0.01)
    raise AssertionError("timed out waiting for %s" % what)


class FakeMcu(object):
    """A fake ATmega on the pty master: reads request lines, writes reply lines."""

    def __init__(self, master_fd):
        self.fd = master_fd
        self.received = []
        self.late_sent = threading.Event()
        self.vanished = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _send(self, data):
        os.write(self.fd, data)

    def _reply(self, line):
        if line == b"PING":
            self._send(b"PONG\n")
        elif line.startswith(b"ECHO "):
            self._send(line[5:] + b"\n")
        elif line.startswith(b"SLOW "):
            time.sleep(SLOW_DELAY_S)
            self._send(b"LATE " + line[5:] + b"\n")
            self.late_sent.set()
        elif line == b"GARBAGE":
            self._send(b"\xff\xfe\x01zz\n")
        elif line == b"LONG":
            self._send(b"X" * 300 + b"\n")
        elif line == b"SPLIT":
            self._send(b"PO")
            time.sleep(0.05)
            self._send(b"NG\n")
        elif line == b"TWO":
            self._send(b"ONE\nEXTRA\n")
        elif line == b"SILENT":
            pass
        elif line == b"VANISH":
            self.vanished.set()
            return False
        else:
            self._send(b"? " + line + b"\n")
        return True

    def _run(self):
        import select

        buf = b""
        while not self._stop.is_set():
            r, _, _ = select.select([self.fd], [], [], 0.05)
            if not r:
                continue
            try:
                data = os.read(self.fd, 4096)
            except OSError:
                return
            buf += data
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                self.received.append(line)
                if not self._reply(line):
                    os.close(self.fd)
                    return

    def stop(self):
        self._stop.set()
        self._thread.join(2.0)
        if not self.vanished.is_set():
            try:
                os.close(self.fd)
            except OSError:
                pass


class Pty(object):
    """A pty pair exposed at a stable symlink path, with a FakeMcu on the master."""

    def __init__(self, link):
        self.link = link
        self.mcu = None
        self.slave = None
        self.attach()

    def attach(self):
        """Create a fresh pty pair and (re)point the symlink at its slave."""
        master, slave = os.openpty()
        tty.setraw(slave)  # no echo/line discipline before the bridge configures it
        tmp = self.link + ".tmp"
        if os.path.lexists(tmp):
            os.unlink(tmp)
        os.symlink(os.ttyname(slave), tmp)
        os.rename(tmp, self.link)
        self.slave = slave
        self.mcu = FakeMcu(master)

    def close(self):
        if self.mcu is not None:
            self.mcu.stop()
        if self.slave is not None:
            os.close(self.slave)
            self.slave = None


class BridgeProcess(object):
    """The bridge running as a subprocess; collects stderr lines, knows its port."""

    def __init__(self, serial_path, extra_args=(), python=None, env=None, backend="termios"):
        cmd = [python or sys.executable, BRIDGE, "--serial", serial_path,
               "--listen", "127.0.0.1:0", "--timeout-s", str(REPLY_TIMEOUT_S),
               "--log-level", "debug", "--serial-backend", backend] + list(extra_args)
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, env=env)
        self.lines = []
        self._reader = threading.Thread(target=self._read_stderr, daemon=True)
        self._reader.start()
        self.port = None

        def bound():
            for line in self.lines:
                m = re.search(r"listening on 127\.0\.0\.1:(\d+)", line)
                if m:
                    self.port = int(m.group(1))
                    return True
            if self.proc.poll() is not None:
                raise AssertionError("bridge exited early:\n" + self.log())
            return False

        wait_for(bound, what="bridge to listen")

    def _read_stderr(self):
        for raw in iter(self.proc.stderr.readline, b""):
            self.lines.append(raw.decode("ascii", "replace").rstrip("\n"))

    def log(self):
        return "\n".join(self.lines)

    def wait_log(self, pattern, what=None):
        wait_for(lambda: any(re.search(pattern, l) for l in self.lines),
                 what=what or ("log line %r" % pattern))

    def connect(self):
        return Client(self.port)

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(WAIT_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._reader.join(2.0)
        self.proc.stderr.close()


class Client(object):
    """A line-oriented TCP client for the tests."""

    def __init__(self, port):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=WAIT_S)
        self.buf = b""

    def send(self, data):
        self.sock.sendall(data)

    def recv_line(self):
        """Next line without its newline, or None on EOF."""
        while b"\n" not in self.buf:
            data = self.sock.recv(4096)
            if not data:
                return None
            self.buf += data
        line, self.buf = self.buf.split(b"\n", 1)
        return line

    def request(self, line):
        self.send(line + b"\n")
        return self.recv_line()

    def close(self):
        self.sock.close()


@pytest.fixture
def pty(tmp_path):
    p = Pty(str(tmp_path / "ttyFAKE"))
    yield p
    p.close()


@pytest.fixture
def start_bridge(pty):
    started = []

    def start(*extra_args, **kw):
        b = BridgeProcess(kw.pop("serial", pty.link), extra_args, **kw)
        started.append(b)
        return b

    yield start
    for b in started:
        b.stop()


@pytest.fixture
def bridge(start_bridge):
    b = start_bridge()
    b.wait_log(r"serial: opened")
    return b


# --------------------------------------------------------------------------- unit tests

def test_line_reader_splits_and_limits():
    r = cb.LineReader(8)
    r.feed(b"ab\r\ncd\n1234567\n12345678\n")
    assert r.events == [("line", b"ab"), ("line", b"cd"), ("line", b"1234567"),
                        ("too_long", None)]
    r.reset()
    r.feed(b"x" * 20)  # no newline yet: discarded on the fly, bounded buffer
    assert r.discarding and len(r.buf) == 0 and r.events == []
    r.feed(b"yyy\nok\n")
    assert r.events == [("too_long", None), ("line", b"ok")]


def test_parse_listen_and_helpers():
    assert cb.parse_listen("0.0.0.0:5555") == ("0.0.0.0", 5555)
    assert cb.parse_listen("[::1]:80") == ("::1", 80)
    assert cb.parse_listen(":7") == ("0.0.0.0", 7)
    for bad in ("nocolon", "host:", "host:x", "h:70000"):
        with pytest.raises(ValueError):
            cb.parse_listen(bad)
    assert cb.has_bad_bytes(b"a\tb") and cb.has_bad_bytes(b"\xff")
    assert not cb.has_bad_bytes(b"MOVE 1.0 -0.5 ~")
    assert cb.constant_time_equal(b"tok", b"tok") and not cb.constant_time_equal(b"tok", b"tak")
    assert cb.sanitize_text(u"bad\x00text\u00e9", 6) == b"bad?te"


# --------------------------------------------------------------------------- forwarding

def test_round_trip_and_pipelining(bridge, pty):
    c = bridge.connect()
    assert c.request(b"PING") == b"PONG"
    assert c.request(b"ECHO hello world") == b"hello world"
    assert c.request(b"SPLIT") == b"PONG"  # reply arriving in two chunks
    c.send(b"PING\r\nECHO a\n\nECHO b\n")  # pipelined, CRLF, a blank line (ignored)
    assert [c.recv_line() for _ in range(3)] == [b"PONG", b"a", b"b"]
    assert pty.mcu.received == [b"PING", b"ECHO hello world", b"SPLIT", b"PING",
                                b"ECHO a", b"ECHO b"]
    c.close()


def test_extra_reply_lines_are_discarded(bridge):
    c = bridge.connect()
    assert c.request(b"TWO") == b"ONE"
    assert c.request(b"PING") == b"PONG"  # not the stray "EXTRA"


def test_line_too_long(bridge, pty):
    c = bridge.connect()
    at_limit = b"ECHO " + b"y" * (128 - 1 - 5)  # 128 bytes with the newline: allowed
    assert c.request(at_limit) == at_limit[5:]
    assert c.request(at_limit + b"z") == b"ERR 3 line too long"
    c.send(b"ECHO ")  # a 1000-byte line arriving in pieces
    for _ in range(10):
        c.send(b"q" * 100)
    assert c.request(b"") == b"ERR 3 line too long"
    assert c.request(b"PING") == b"PONG"
    assert pty.mcu.received == [at_limit, b"PING"]  # nothing over-long was forwarded
    assert c.request(b"LONG") == b"ERR 3 reply line too long"
    assert c.request(b"PING") == b"PONG"


def test_bad_bytes(bridge, pty):
    c = bridge.connect()
    assert c.request(b"PI\x01NG") == b"ERR 4 bad bytes"
    assert c.request(b"caf\xc3\xa9") == b"ERR 4 bad bytes"
    assert c.request(b"GARBAGE") == b"ERR 4 bad bytes in reply"
    assert c.request(b"PING") == b"PONG"
    assert pty.mcu.received == [b"GARBAGE", b"PING"]


def test_random_garbage_does_not_crash(bridge):
    c = bridge.connect()
    rng = random.Random(1234)
    blob = bytes(bytearray(rng.randrange(256) for _ in range(20000)))
    c.send(blob + b"\n")
    c.close()

    def new_client_pongs():
        # The bridge may still be answering the queued garbage lines of the closed
        # client; until it notices the disconnect, new clients are refused as busy.
        c = bridge.connect()
        try:
            return c.request(b"PING") == b"PONG"
        except socket.error:
            return False
        finally:
            c.close()

    wait_for(new_client_pongs, what="bridge to serve a new client")
    assert bridge.proc.poll() is None


def test_timeout_then_recovery_late_reply_flushed(bridge, pty):
    c = bridge.connect()
    t0 = time.time()
    assert c.request(b"SLOW 1") == b"ERR 5 timeout no reply from microcontroller"
    assert time.time() - t0 < REPLY_TIMEOUT_S + 2.0
    assert pty.mcu.late_sent.wait(WAIT_S)  # the late reply is now on the wire
    bridge.wait_log(r"discarding .*LATE 1", what="late reply to be discarded")
    assert c.request(b"PING") == b"PONG"
    assert c.request(b"SILENT") == b"ERR 5 timeout no reply from microcontroller"
    assert c.request(b"ECHO ok") == b"ok"


# --------------------------------------------------------------------------- clients

def test_second_client_refused(bridge):
    a = bridge.connect()
    assert a.request(b"PING") == b"PONG"
    b = bridge.connect()
    assert b.recv_line() == b"ERR busy another client is connected"
    assert b.recv_line() is None  # and closed
    assert a.request(b"ECHO still here") == b"still here"


def test_client_disconnect_then_new_client(bridge, pty):
    a = bridge.connect()
    assert a.request(b"PING") == b"PONG"
    a.close()
    b = bridge.connect()
    assert b.request(b"ECHO b") == b"b"
    b.send(b"SLOW 2\n")  # disconnect while a reply is pending
    wait_for(lambda: b"SLOW 2" in pty.mcu.received, what="SLOW to be forwarded")
    b.close()
    assert pty.mcu.late_sent.wait(WAIT_S)
    c = bridge.connect()
    assert c.request(b"PING") == b"PONG"  # not "LATE 2"
    assert bridge.proc.poll() is None


def test_token_accepted(start_bridge, pty):
    b = start_bridge("--token", "s3cret")
    c = b.connect()
    assert c.request(b"AUTH s3cret") == b"OK auth"
    assert c.request(b"PING") == b"PONG"
    assert pty.mcu.received == [b"PING"]  # AUTH is not forwarded


@pytest.mark.parametrize("first", [b"AUTH wrong", b"AUTH s3cretX", b"AUTH", b"PING",
                                   b"A" * 500, b"AUTH s3cre\x00"])
def test_token_rejected(start_bridge, pty, first):
    b = start_bridge("--token", "s3cret")
    c = b.connect()
    assert c.request(first) == b"ERR 6 unauthorized"
    assert c.recv_line() is None  # closed
    c = b.connect()  # the bridge serves the next client
    assert c.request(b"AUTH s3cret") == b"OK auth"
    assert pty.mcu.received == []


# --------------------------------------------------------------------------- serial port

def test_serial_vanishes_then_comes_back(bridge, pty):
    c = bridge.connect()
    assert c.request(b"PING") == b"PONG"
    reply = c.request(b"VANISH")
    assert reply.startswith(b"ERR 7 serial error "), reply
    reply = c.request(b"PING")  # port is gone: immediate ERR 7, no crash
    assert reply.startswith(b"ERR 7 serial error "), reply
    assert bridge.proc.poll() is None
    os.close(pty.slave)
    pty.slave = None
    pty.attach()  # "plug the device back in" at the same path

    def pong():
        return c.request(b"PING") == b"PONG"

    wait_for(pong, what="bridge to reopen the port")
    assert c.request(b"ECHO back") == b"back"


def test_serial_missing_at_startup(start_bridge, pty, tmp_path):
    link = str(tmp_path / "late")
    b = start_bridge(serial=link)
    c = b.connect()
    reply = c.request(b"PING")
    assert reply.startswith(b"ERR 7 serial error port not open"), reply
    os.symlink(os.ttyname(pty.slave), link)
    wait_for(lambda: c.request(b"PING") == b"PONG", what="port to appear")


@pytest.mark.skipif(cb._pyserial is None, reason="pyserial not installed")
def test_pyserial_backend(start_bridge, pty):
    b = start_bridge(backend="pyserial")
    b.wait_log(r"serial: opened .*PySerialSerial")
    c = b.connect()
    assert c.request(b"PING") == b"PONG"
    assert c.request(b"SPLIT") == b"PONG"
    assert c.request(b"GARBAGE") == b"ERR 4 bad bytes in reply"
    assert c.request(b"SLOW 3") == b"ERR 5 timeout no reply from microcontroller"
    assert pty.mcu.late_sent.wait(WAIT_S)
    b.wait_log(r"discarding .*LATE 3", what="late reply to be discarded")
    assert c.request(b"ECHO x") == b"x"
    assert c.request(b"VANISH").startswith(b"ERR 7 serial error ")
    os.close(pty.slave)
    pty.slave = None
    pty.attach()
    wait_for(lambda: c.request(b"PING") == b"PONG", what="bridge to reopen the port")


# --------------------------------------------------------------------------- shutdown

@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_clean_exit_on_signal(bridge, sig):
    c = bridge.connect()
    assert c.request(b"PING") == b"PONG"
    bridge.proc.send_signal(sig)
    assert bridge.proc.wait(WAIT_S) == 0
    assert c.recv_line() is None
    bridge.wait_log(r"shutting down \(%s\)" % ("SIGTERM" if sig == signal.SIGTERM else "SIGINT"))
    assert "Traceback" not in bridge.log()


def test_bad_arguments_exit_nonzero(tmp_path):
    for args in (["--listen", "nope"], ["--listen", "127.0.0.1:0", "--baud", "12345"],
                 ["--listen", "127.0.0.1:0", "--token", ""],
                 ["--listen", "127.0.0.1:0", "--token", "tab\there"],
                 ["--listen", "127.0.0.1:0", "--max-line", "4"]):
        p = subprocess.run([sys.executable, BRIDGE, "--serial", "/dev/null",
                            "--serial-backend", "termios"] + args,
                           capture_output=True, timeout=WAIT_S)
        assert p.returncode == 2, (args, p.stderr)


# --------------------------------------------------------------------------- Python 2.7

def _python2():
    """A working python2.7 interpreter (PATH or pyenv), or None."""
    candidates = [shutil.which("python2.7"), shutil.which("python2")]
    candidates += sorted(glob.glob(os.path.expanduser("~/.pyenv/versions/2.7*/bin/python2.7")))
    for exe in candidates:
        if not exe:
            continue
        try:
            ok = subprocess.run([exe, "-c", "import sys; assert sys.version_info[0] == 2"],
                                capture_output=True, timeout=WAIT_S).returncode == 0
        except (OSError, subprocess.TimeoutExpired):
            ok = False
        if ok:
            return exe
    return None


PYTHON2 = _python2()


@pytest.mark.skipif(PYTHON2 is None, reason="no working python2.7 found")
def test_python2_compiles(tmp_path):
    p = subprocess.run([PYTHON2, "-c", "import py_compile, sys; "
                        "py_compile.compile(sys.argv[1], cfile=sys.argv[2], doraise=True)",
                        BRIDGE, str(tmp_path / "crawler_bridge.pyc")],
                       capture_output=True, timeout=WAIT_S)
    assert p.returncode == 0, p.stderr


@pytest.mark.skipif(PYTHON2 is None, reason="no working python2.7 found")
def test_python2_smoke(start_bridge, pty):
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    b = start_bridge("--token", "t", python=PYTHON2, env=env)
    b.wait_log(r"serial: opened")
    c = b.connect()
    assert c.request(b"AUTH t") == b"OK auth"
    assert c.request(b"PING") == b"PONG"
    assert c.request(b"x" * 200) == b"ERR 3 line too long"
    assert c.request(b"\xff") == b"ERR 4 bad bytes"
    assert c.request(b"SILENT") == b"ERR 5 timeout no reply from microcontroller"
    assert c.request(b"VANISH").startswith(b"ERR 7 serial error ")
    b.proc.send_signal(signal.SIGTERM)
    assert b.proc.wait(WAIT_S) == 0
