"""A tiny stand-in for the Hugging Face Hub on 127.0.0.1: the API subset that
``huggingface_hub`` uses for create_repo / upload_folder / tags with Xet disabled
(lerobot_plugin_api.md §5). Uploaded files land in ``self.files`` (path -> bytes) so a
test can check what arrived; unknown calls are recorded and answered 404.
"""

from __future__ import annotations

import base64
import json
import re
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer


class HubState:
    def __init__(self) -> None:
        self.repos: list[dict] = []
        self.files: dict[str, dict[str, bytes]] = {}  # repo -> path -> content
        self.lfs: dict[str, bytes] = {}  # sha256 -> content
        self.tags: dict[str, list[str]] = {}
        self.unknown: list[str] = []
        self.lock = threading.Lock()


def _handler(state: HubState, endpoint: list[str]) -> type[BaseHTTPRequestHandler]:
    repo_re = r"(?P<repo>[^/]+/[^/]+)"

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args) -> None:  # keep test output clean
            pass

        def _body(self) -> bytes:
            return self.rfile.read(int(self.headers.get("Content-Length") or 0))

        def _json(self, payload, status: int = 200, headers: dict | None = None) -> None:
            data = json.dumps(payload).encode()
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            for k, v in (headers or {}).items():
                self.send_header(k, v)
            self.end_headers()
            self.wfile.write(data)

        def _unknown(self) -> None:
            with state.lock:
                state.unknown.append(f"{self.command} {self.path}")
            self._json({"error": "not implemented"}, 404, {"X-Error-Code": "EntryNotFound"})

        def do_POST(self) -> None:  # noqa: N802 (http.server API)
            body = self._body()
            path = self.path.split("?")[0]
            if path == "/api/repos/create":
                req = json.loads(body)
                repo = f"{req.get('organization') or 'user'}/{req['name']}" if "/" not in req["name"] else req["name"]
                with state.lock:
                    state.repos.append(req)
                    state.files.setdefault(repo, {})
                return self._json({"url": f"{endpoint[0]}/datasets/{repo}", "name": repo})
            if path == "/api/validate-yaml":
                return self._json({"errors": [], "warnings": []})
            if m := re.fullmatch(rf"/api/datasets/{repo_re}/preupload/(?P<rev>[^/]+)", path):
                files = json.loads(body)["files"]
                modes = [
                    {
                        "path": f["path"],
                        "uploadMode": "lfs" if f["path"].endswith((".mp4", ".parquet")) else "regular",
                        "shouldIgnore": False,
                    }
                    for f in files
                ]
                return self._json({"files": modes})
            if m := re.fullmatch(rf"/datasets/{repo_re}\.git/info/lfs/objects/batch", path):
                objects = json.loads(body)["objects"]
                actions = [
                    {
                        "oid": o["oid"],
                        "size": o["size"],
                        "authenticated": True,
                        "actions": {"upload": {"href": f"{endpoint[0]}/lfs-store/{o['oid']}"}},
                    }
                    for o in objects
                ]
                return self._json({"transfer": "basic", "objects": actions})
            if m := re.fullmatch(rf"/api/datasets/{repo_re}/commit/(?P<rev>[^/]+)", path):
                repo = m["repo"]
                with state.lock:
                    store = state.files.setdefault(repo, {})
                    for line in body.decode().splitlines():
                        item = json.loads(line)
                        if item["key"] == "file":
                            store[item["value"]["path"]] = base64.b64decode(item["value"]["content"])
                        elif item["key"] == "lfsFile":
                            store[item["value"]["path"]] = state.lfs[item["value"]["oid"]]
                return self._json({"commitUrl": f"{endpoint[0]}/datasets/{repo}/commit/0", "commitOid": "0" * 40})
            if m := re.fullmatch(rf"/api/datasets/{repo_re}/tag/(?P<rev>[^/]+)", path):
                with state.lock:
                    state.tags.setdefault(m["repo"], []).append(json.loads(body)["tag"])
                return self._json({})
            return self._unknown()

        def do_PUT(self) -> None:  # noqa: N802
            if m := re.fullmatch(r"/lfs-store/(?P<oid>[0-9a-f]{64})", self.path):
                data = self._body()
                with state.lock:
                    state.lfs[m["oid"]] = data
                self.send_response(200)
                self.send_header("Content-Length", "0")
                self.end_headers()
                return None
            return self._unknown()

        def do_DELETE(self) -> None:  # noqa: N802
            if re.fullmatch(rf"/api/datasets/{repo_re}/tag/[^/]+", self.path):
                return self._json({"error": "no such tag"}, 404, {"X-Error-Code": "RevisionNotFound"})
            return self._unknown()

        def do_GET(self) -> None:  # noqa: N802
            return self._unknown()

    return Handler


class LocalHub:
    """Context manager: ``with LocalHub() as hub: hub.endpoint`` -> ``http://127.0.0.1:PORT``."""

    def __init__(self) -> None:
        self.state = HubState()
        self._endpoint = [""]
        self._server = ThreadingHTTPServer(("127.0.0.1", 0), _handler(self.state, self._endpoint))
        self.endpoint = f"http://127.0.0.1:{self._server.server_address[1]}"
        self._endpoint[0] = self.endpoint
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)

    def __enter__(self) -> LocalHub:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._server.shutdown()
        self._server.server_close()
