"""The study web app: standard-library HTTP server over a study folder.

Routes
  ``GET /`` and ``GET /<file>``      files under ``STUDY/public/`` only (no ``..``, no dot
                                     files, no symlinks that lead out of the folder)
  ``GET /api/progress?rater=ID``     ``{"rater", "known", "total", "done", "next", "practice",
                                     "undo_window_s"}``; ``next`` is the next unanswered trial
                                     (id and image paths) or null; ``known`` whether the rater
                                     exists; ``practice`` the practice trial (never stored)
  ``POST /api/rater``                JSON ``{"rater"}``: create the rater (the page asks the
                                     person to confirm a new id first)
  ``POST /api/undo``                 JSON ``{"rater", "trial"}``: delete that answer if it is
                                     the rater's latest and at most UNDO_WINDOW_S old; 200 with
                                     the progress, 409 when too late or not the latest
  ``POST /api/answer``               JSON ``{"rater", "trial", "choice", "time_ms"}``;
                                     200 after the answer is committed, 409 when the rater
                                     already answered the trial (the first answer stays),
                                     404 for an unknown trial, 400 for malformed JSON or
                                     fields, 413 for a body over 16 KiB

Each rater sees the trials in their own fixed order (a hash of study, rater and trial), so a
reload or a new browser resumes at the first unanswered trial.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, unquote, urlsplit

from eval.study.store import DB_FILE, AnswerStore
from recon.errors import ReconError

MAX_BODY = 16 * 1024
MAX_DRAIN = 1024 * 1024  # oversized bodies up to this size are read and dropped
RATER_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.@-]{0,63}")
ANSWER_FIELDS = {"rater", "trial", "choice", "time_ms"}
UNDO_FIELDS = {"rater", "trial"}
UNDO_WINDOW_S = 8.0  # seconds after an answer in which it can be taken back
MAX_TIME_MS = 24 * 3600 * 1000
CONTENT_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
                 ".css": "text/css; charset=utf-8", ".json": "application/json",
                 ".png": "image/png", ".jpg": "image/jpeg"}
CSP = "default-src 'self'; img-src 'self'; script-src 'self'; style-src 'self'"


class BadRequest(Exception):
    """A request the server refuses: its HTTP status and a short reason."""

    def __init__(self, status: HTTPStatus, reason: str) -> None:
        super().__init__(reason)
        self.status = status
        self.reason = reason


class StudyApp:
    """State shared by the request handlers: the trial list and the answer store."""

    def __init__(self, study: str | Path) -> None:
        self.study = Path(study)
        self.public = (self.study / "public").resolve()
        manifest_file = self.public / "trials.json"
        if not manifest_file.is_file():
            raise ReconError(f"{self.study}: not a study folder (missing public/trials.json); "
                             "build one with 'recon-study build'")
        try:
            manifest = json.loads(manifest_file.read_text())
            self.study_id = str(manifest["study"])
            self.trials = {t["id"]: t for t in manifest["trials"]}
            self.practice = manifest.get("practice")
        except (json.JSONDecodeError, KeyError, TypeError) as err:
            raise ReconError(f"{manifest_file}: malformed trial list ({err!r})") from None
        self.store = AnswerStore(self.study / DB_FILE)

    def order(self, rater: str) -> list[str]:
        def rank(trial: str) -> bytes:
            return hashlib.sha256(f"{self.study_id}\0{rater}\0{trial}".encode()).digest()
        return sorted(self.trials, key=rank)

    def progress(self, rater: str) -> dict:
        done = self.store.answered(rater) & self.trials.keys()
        nxt = next((t for t in self.order(rater) if t not in done), None)
        return {"rater": rater, "known": self.store.known(rater), "total": len(self.trials),
                "done": len(done), "next": self.trials[nxt] if nxt else None,
                "practice": self.practice, "undo_window_s": UNDO_WINDOW_S}

    def _json(self, body: bytes, fields: set[str]) -> dict:
        try:
            doc = json.loads(body.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError):
            raise BadRequest(HTTPStatus.BAD_REQUEST, "body is not valid JSON") from None
        if not isinstance(doc, dict) or set(doc) != fields:
            raise BadRequest(HTTPStatus.BAD_REQUEST,
                             f"expected a JSON object with exactly {sorted(fields)}")
        return doc

    def register(self, body: bytes) -> tuple[HTTPStatus, dict]:
        rater = check_rater(self._json(body, {"rater"})["rater"])
        self.store.register(rater)
        return HTTPStatus.OK, self.progress(rater)

    def undo(self, body: bytes) -> tuple[HTTPStatus, dict]:
        doc = self._json(body, UNDO_FIELDS)
        rater = check_rater(doc["rater"])
        if not isinstance(doc["trial"], str) or doc["trial"] not in self.trials:
            raise BadRequest(HTTPStatus.NOT_FOUND, "unknown trial")
        undone = self.store.undo(rater, doc["trial"], UNDO_WINDOW_S)
        status = HTTPStatus.OK if undone else HTTPStatus.CONFLICT
        return status, {"undone": undone, **self.progress(rater)}

    def answer(self, body: bytes) -> tuple[HTTPStatus, dict]:
        try:
            doc = json.loads(body.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError):
            raise BadRequest(HTTPStatus.BAD_REQUEST, "body is not valid JSON") from None
        if not isinstance(doc, dict) or set(doc) != ANSWER_FIELDS:
            raise BadRequest(HTTPStatus.BAD_REQUEST,
                             f"expected a JSON object with exactly {sorted(ANSWER_FIELDS)}")
        rater = check_rater(doc["rater"])
        trial, choice, time_ms = doc["trial"], doc["choice"], doc["time_ms"]
        if choice not in ("left", "right", "equal"):
            raise BadRequest(HTTPStatus.BAD_REQUEST, "choice must be left, right or equal")
        if not (isinstance(time_ms, int) and not isinstance(time_ms, bool)
                and 0 <= time_ms <= MAX_TIME_MS):
            raise BadRequest(HTTPStatus.BAD_REQUEST,
                             f"time_ms must be an integer in [0, {MAX_TIME_MS}]")
        if not isinstance(trial, str) or not 0 < len(trial) <= 64:
            raise BadRequest(HTTPStatus.BAD_REQUEST, "trial must be a trial id string")
        if trial not in self.trials:
            raise BadRequest(HTTPStatus.NOT_FOUND, "unknown trial")
        stored = self.store.add(rater, trial, choice, time_ms)
        status = HTTPStatus.OK if stored else HTTPStatus.CONFLICT
        return status, {"stored": stored, **self.progress(rater)}

    def static_file(self, raw_path: str) -> Path:
        """The file under public/ a request path names; BadRequest otherwise."""
        if not raw_path.startswith("/") or raw_path.startswith("//"):
            raise BadRequest(HTTPStatus.BAD_REQUEST, "request path must be origin-relative")
        try:
            path = unquote(urlsplit(raw_path).path, errors="strict")
        except (UnicodeDecodeError, ValueError):
            raise BadRequest(HTTPStatus.BAD_REQUEST, "request path is not valid UTF-8") from None
        parts = path.split("/")[1:]
        if parts == [""]:
            parts = ["index.html"]
        bad = any(p in ("", ".", "..") or p.startswith(".") for p in parts)
        if bad or "\\" in path or "\0" in path:
            raise BadRequest(HTTPStatus.NOT_FOUND, "no such file")
        candidate = self.public.joinpath(*parts)
        try:
            resolved = candidate.resolve(strict=True)
        except (OSError, RuntimeError):
            raise BadRequest(HTTPStatus.NOT_FOUND, "no such file") from None
        if not resolved.is_relative_to(self.public) or not resolved.is_file():
            raise BadRequest(HTTPStatus.NOT_FOUND, "no such file")
        return resolved


def check_rater(value: object) -> str:
    if not isinstance(value, str) or not RATER_PATTERN.fullmatch(value):
        raise BadRequest(HTTPStatus.BAD_REQUEST, "rater id must be 1-64 letters, digits or "
                         "_ . @ -, starting with a letter or digit")
    return value


class StudyHandler(BaseHTTPRequestHandler):
    """Request handler; ``app`` is set on a subclass by :func:`make_server`."""

    app: StudyApp
    quiet = False
    timeout = 30  # seconds a client may take to send a request
    server_version = "recon-study"
    sys_version = ""

    def do_GET(self) -> None:  # noqa: N802 - http.server's naming
        self._dispatch(head=False)

    def do_HEAD(self) -> None:  # noqa: N802
        self._dispatch(head=True)

    def do_POST(self) -> None:  # noqa: N802
        try:
            route = {"/api/answer": self.app.answer, "/api/rater": self.app.register,
                     "/api/undo": self.app.undo}.get(urlsplit(self.path).path)
            if route is None:
                raise BadRequest(HTTPStatus.NOT_FOUND, "no such endpoint")
            status, doc = route(self._read_body())
            self._send_json(status, doc)
        except BadRequest as err:
            self._send_json(err.status, {"error": err.reason})

    def _dispatch(self, head: bool) -> None:
        try:
            split = urlsplit(self.path)
            if split.path == "/api/progress":
                query = parse_qs(split.query, keep_blank_values=True)
                rater = check_rater(query.get("rater", [""])[0])
                self._send_json(HTTPStatus.OK, self.app.progress(rater), head=head)
            else:
                self._send_file(self.app.static_file(self.path), head=head)
        except BadRequest as err:
            self._send_json(err.status, {"error": err.reason}, head=head)

    def _read_body(self) -> bytes:
        if self.headers.get("Transfer-Encoding"):
            raise BadRequest(HTTPStatus.BAD_REQUEST, "chunked bodies are not accepted")
        length = self.headers.get("Content-Length", "")
        if not length.isdigit():
            raise BadRequest(HTTPStatus.BAD_REQUEST, "Content-Length header required")
        if int(length) > MAX_BODY:
            if int(length) <= MAX_DRAIN:  # read it away so the client sees the answer
                left = int(length)
                while left > 0 and (chunk := self.rfile.read(min(65536, left))):
                    left -= len(chunk)
            self.close_connection = True  # never parse a left-over body as a request
            raise BadRequest(HTTPStatus.REQUEST_ENTITY_TOO_LARGE,
                             f"body over {MAX_BODY} bytes")
        body = self.rfile.read(int(length))
        if len(body) != int(length):
            raise BadRequest(HTTPStatus.BAD_REQUEST, "body shorter than Content-Length")
        return body

    def _send_json(self, status: HTTPStatus, doc: dict, head: bool = False) -> None:
        data = json.dumps(doc).encode()
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Cache-Control", "no-store")
        self._common_headers(len(data))
        if not head:
            self.wfile.write(data)

    def _send_file(self, file: Path, head: bool) -> None:
        data = file.read_bytes()
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type",
                         CONTENT_TYPES.get(file.suffix.lower(), "application/octet-stream"))
        self.send_header("Cache-Control", "no-cache")
        self._common_headers(len(data))
        if not head:
            self.wfile.write(data)

    def _common_headers(self, length: int) -> None:
        self.send_header("Content-Length", str(length))
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Content-Security-Policy", CSP)
        if self.close_connection:
            self.send_header("Connection", "close")
        self.end_headers()

    def log_message(self, format: str, *args) -> None:  # noqa: A002 - base signature
        if not self.quiet:
            sys.stderr.write(f"{self.address_string()} {format % args}\n")


def make_server(study: str | Path, host: str = "127.0.0.1", port: int = 8000,
                quiet: bool = False) -> ThreadingHTTPServer:
    """A ready-to-serve threaded server for ``study``; raises ReconError when it cannot bind."""
    app = StudyApp(study)
    handler = type("BoundStudyHandler", (StudyHandler,), {"app": app, "quiet": quiet})
    try:
        server = ThreadingHTTPServer((host, port), handler)
    except (OSError, OverflowError) as err:
        app.store.close()
        raise ReconError(f"cannot listen on {host}:{port} ({err})") from None
    server.daemon_threads = True
    server.app = app  # type: ignore[attr-defined]
    return server
