"""The study server on loopback: parallel raters, a SIGKILL mid-study, hostile requests."""

from __future__ import annotations

import hashlib
import http.client
import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from test_study_support import make_two_runs

from eval.study.build import BuildSettings, build_study
from eval.study.runs import read_run

RATERS = [f"rater{k}" for k in range(8)]


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("server")
    ours, base = make_two_runs(root, [f"s{k}" for k in range(6)])
    build_study([(read_run(ours), read_run(base))], root / "study",
                BuildSettings(catch_rate=0.34, seed=3, size=48))
    return root / "study"


class Server:
    """``recon-study serve`` in a subprocess on a free loopback port."""

    def __init__(self, study: Path) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "eval.study.cli", "serve", str(study), "--port", "0",
             "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        assert "serving study" in line, self.proc.stderr.read()
        self.port = int(line.split("http://127.0.0.1:")[1].split("/")[0])

    def request(self, method: str, path: str, body: object = None) -> tuple[int, dict]:
        conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=20)
        try:
            data = None if body is None else (body if isinstance(body, bytes)
                                              else json.dumps(body).encode())
            conn.request(method, path, body=data,
                         headers={"Content-Type": "application/json"} if data else {})
            response = conn.getresponse()
            raw = response.read()
            return response.status, json.loads(raw) if raw.startswith(b"{") else {}
        finally:
            conn.close()

    def raw(self, request: bytes) -> bytes:
        with socket.create_connection(("127.0.0.1", self.port), timeout=20) as sock:
            sock.sendall(request)
            chunks = []
            while chunk := sock.recv(65536):
                chunks.append(chunk)
        return b"".join(chunks)

    def kill(self) -> None:
        os.kill(self.proc.pid, signal.SIGKILL)
        self.proc.wait(timeout=20)
        self.proc.stdout.close()
        self.proc.stderr.close()

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.kill()


def choice_of(rater: str, trial: str) -> str:
    return ("left", "right", "equal")[hashlib.sha256(f"{rater}/{trial}".encode()).digest()[0] % 3]


def stored_answers(study: Path, raters: list[str] | None = None) -> list[tuple[str, str, str]]:
    conn = sqlite3.connect(study / "responses.sqlite")
    try:
        rows = conn.execute("SELECT rater, trial, choice FROM answers").fetchall()
        return [row for row in rows if row[0] in raters] if raters else rows
    finally:
        conn.close()


def rate(server: Server, rater: str, log: dict, lock: threading.Lock,
         halfway: threading.Event, target: int) -> None:
    """Answer trials until done or the server goes away; record what was sent and acked."""
    try:
        while True:
            status, progress = server.request("GET", f"/api/progress?rater={rater}")
            assert status == 200
            if progress["next"] is None:
                return
            trial = progress["next"]["id"]
            with lock:
                log["sent"].append((rater, trial))
            status, reply = server.request("POST", "/api/answer", {
                "rater": rater, "trial": trial, "choice": choice_of(rater, trial),
                "time_ms": 1200})
            assert status == 200 and reply["stored"], (status, reply)
            with lock:
                log["acked"].append((rater, trial, choice_of(rater, trial)))
                if len(log["acked"]) >= target:
                    halfway.set()
    except (OSError, http.client.HTTPException):
        with lock:
            log["errors"] += 1


def run_raters(server: Server, log: dict, target: int) -> threading.Event:
    lock, halfway = threading.Lock(), threading.Event()
    threads = [threading.Thread(target=rate, args=(server, r, log, lock, halfway, target))
               for r in RATERS]
    for t in threads:
        t.start()
    return halfway, threads


def test_parallel_raters_survive_sigkill_and_restart(study):
    trials = json.loads((study / "public" / "trials.json").read_text())["trials"]
    total = len(RATERS) * len(trials)
    log = {"sent": [], "acked": [], "errors": 0}
    server = Server(study)
    try:
        halfway, threads = run_raters(server, log, target=total // 2)
        assert halfway.wait(timeout=120)
        server.kill()  # mid-study, with requests in flight
        for t in threads:
            t.join(timeout=60)
    finally:
        server.stop()
    acked_before_kill = list(log["acked"])
    after_kill = stored_answers(study, RATERS)
    assert set(acked_before_kill) <= set(after_kill)  # every acknowledged answer survived
    assert len(acked_before_kill) < total  # the kill happened mid-study

    server = Server(study)
    try:
        for rater in RATERS:  # progress resumes from what is stored
            status, progress = server.request("GET", f"/api/progress?rater={rater}")
            assert progress["done"] == sum(1 for a in after_kill if a[0] == rater)
        halfway, threads = run_raters(server, log, target=total + 1)
        for t in threads:
            t.join(timeout=120)
        rater, trial, choice = acked_before_kill[0]
        status, reply = server.request("POST", "/api/answer", {
            "rater": rater, "trial": trial, "time_ms": 5,
            "choice": "equal" if choice != "equal" else "left"})
        assert status == 409 and reply["stored"] is False
    finally:
        server.stop()
    final = stored_answers(study, RATERS)
    keys = [(r, t) for r, t, _ in final]
    print(f"\nanswers sent {len(log['sent'])}, acknowledged {len(log['acked'])}, "
          f"stored {len(final)} (expected {total}); acknowledged before the kill "
          f"{len(acked_before_kill)}, stored at the kill {len(after_kill)}, "
          f"requests cut by the kill {log['errors']}")
    assert len(keys) == len(set(keys)) == total  # complete, none duplicated
    assert set(log["acked"]) <= set(final)
    assert all(c == choice_of(r, t) for r, t, c in final)


def test_hostile_requests_are_refused_and_do_not_touch_answers(study, tmp_path):
    server = Server(study)
    try:
        trial = json.loads((study / "public" / "trials.json").read_text())["trials"][0]["id"]
        ok = {"rater": "probe", "trial": trial, "choice": "left", "time_ms": 10}
        assert server.request("POST", "/api/answer", ok)[0] in (200, 409)
        before = sorted(stored_answers(study))
        bad_bodies = [b"{not json", b"\xff\xfe", b"[1, 2]", b"{}",
                      json.dumps({**ok, "extra": 1}).encode(),
                      json.dumps({**ok, "choice": "LEFT"}).encode(),
                      json.dumps({**ok, "time_ms": True}).encode(),
                      json.dumps({**ok, "time_ms": -1}).encode(),
                      json.dumps({**ok, "rater": "proxy:E-metrics"}).encode(),
                      json.dumps({**ok, "rater": ""}).encode(),
                      json.dumps({**ok, "trial": 7}).encode()]
        for body in bad_bodies:
            assert server.request("POST", "/api/answer", body)[0] == 400, body
        assert server.request("POST", "/api/answer", {**ok, "trial": "t9999"})[0] == 404
        assert server.request("POST", "/api/elsewhere", ok)[0] == 404
        assert server.request("GET", "/api/progress?rater=a/b")[0] == 400
        big = json.dumps({**ok, "rater": "x" * 20_000}).encode()
        assert server.request("POST", "/api/answer", big)[0] == 413
        raw = server.raw(b"POST /api/answer HTTP/1.1\r\nHost: x\r\nContent-Length: 99999999\r\n"
                         b"\r\n")
        assert raw.startswith(b"HTTP/1.0 413") or raw.startswith(b"HTTP/1.1 413")
        raw = server.raw(b"POST /api/answer HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        assert b" 400 " in raw.split(b"\r\n")[0]

        secret = (study / "key.json").read_bytes()
        outside = tmp_path / "outside.txt"
        outside.write_text("outside the study")
        (study / "public" / "leak").symlink_to(study / "key.json")
        (study / "public" / "leakdir").symlink_to(tmp_path, target_is_directory=True)
        attempts = ["/../key.json", "/trials/../../key.json", "/%2e%2e/key.json",
                    "/..%2fkey.json", "/%2E%2E%2Fstudy.json", "/trials/%2e%2e/%2e%2e/key.json",
                    "//etc/passwd", "/etc/passwd", "/%2Fetc%2Fpasswd", "/..\\key.json",
                    "/leak", "/leakdir/outside.txt", "/.%2e/key.json", "/responses.sqlite",
                    "/%00", "/%ff", "http://127.0.0.1/../key.json", "/trials/"]
        for target in attempts:
            reply = server.raw(f"GET {target} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"
                               .encode())
            status = reply.split(b"\r\n")[0]
            assert b" 200 " not in status, (target, status)
            assert secret not in reply and b"outside the study" not in reply
            assert b"root:" not in reply
        reply = server.raw(b"GET /index.html HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        assert b" 200 " in reply.split(b"\r\n")[0] and b"<html" in reply
        reply = server.raw(f"GET /trials/{trial}/left.png HTTP/1.1\r\nHost: x\r\n"
                           "Connection: close\r\n\r\n".encode())
        assert b"image/png" in reply and b"\x89PNG" in reply
        assert sorted(stored_answers(study)) == before
        assert server.proc.poll() is None  # still serving
    finally:
        server.stop()
        for name in ("leak", "leakdir"):
            (study / "public" / name).unlink(missing_ok=True)
