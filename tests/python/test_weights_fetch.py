"""`rarbot weights fetch`: download with sha256 check against a local HTTP server."""

from __future__ import annotations

import hashlib
import http.server
import threading
from pathlib import Path

import pytest

from rarbot.cli import main as cli_main
from rarbot.weights import registry
from rarbot.weights.fetch import download, fetch
from rarbot.weights.registry import WeightsError

PAYLOAD = bytes(range(256)) * 4096  # 1 MiB
OTHER = bytes(reversed(range(256))) * 4096  # what a changed upstream file would serve


class _Handler(http.server.BaseHTTPRequestHandler):
    def log_message(self, *args):  # keep pytest output clean
        pass

    def do_GET(self):
        if self.path == "/truncated.pth":  # announces the full size, sends a third, hangs up
            self.send_response(200)
            self.send_header("Content-Length", str(len(PAYLOAD)))
            self.end_headers()
            self.wfile.write(PAYLOAD[: len(PAYLOAD) // 3])
            self.wfile.flush()
            self.close_connection = True
            return
        if self.path == "/page.html":
            body = b"<html>confirm download</html>"
            self.send_response(200)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)
            return
        body = {"/weights.pth": PAYLOAD, "/other.pth": OTHER}.get(self.path)
        if body is None:
            self.send_error(404)
            return
        self.send_response(200)
        self.send_header("Content-Type", "application/octet-stream")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)


@pytest.fixture(scope="module")
def server():
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


def _leftovers(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir()) if d.exists() else []


def test_download_checks_sha256(server, tmp_path):
    digest = hashlib.sha256(PAYLOAD).hexdigest()
    dest = tmp_path / "w.pth"
    assert download(f"{server}/weights.pth", dest, sha256=digest, progress=False) == digest
    assert dest.read_bytes() == PAYLOAD
    assert _leftovers(tmp_path) == ["w.pth"]


def test_sha256_mismatch_keeps_nothing(server, tmp_path):
    dest = tmp_path / "w.pth"
    with pytest.raises(WeightsError, match="sha256 mismatch"):
        download(f"{server}/weights.pth", dest, sha256="0" * 64, progress=False)
    with pytest.raises(WeightsError, match="starting deadbeef"):
        download(f"{server}/weights.pth", dest, sha256_prefix="deadbeef", progress=False)
    assert _leftovers(tmp_path) == []


def test_interrupted_download_leaves_no_partial_file(server, tmp_path):
    dest = tmp_path / "w.pth"
    with pytest.raises(WeightsError):
        download(f"{server}/truncated.pth", dest, progress=False)
    assert _leftovers(tmp_path) == []


def test_html_page_is_not_a_weight_file(server, tmp_path):
    with pytest.raises(WeightsError, match="HTML page"):
        download(f"{server}/page.html", tmp_path / "w.pth", progress=False)
    assert _leftovers(tmp_path) == []


def test_fetch_registry_entry_prints_unknown_sha(server, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RARBOT_WEIGHTS_DIR", str(tmp_path))
    w = registry.get_weights_file("dino_vits16")
    assert w.sha256 is None  # not published: computed and printed on download
    path = fetch("dino_vits16", url=f"{server}/weights.pth", progress=False)
    assert path == tmp_path / w.filename and path.read_bytes() == PAYLOAD
    assert hashlib.sha256(PAYLOAD).hexdigest() in capsys.readouterr().out
    assert registry.resolve("dino_vits16") == path


def test_first_download_is_locked_and_a_changed_upstream_file_refused(
    server, tmp_path, monkeypatch, capsys
):
    from rarbot.weights import lock

    monkeypatch.setenv("RARBOT_WEIGHTS_DIR", str(tmp_path))
    fetch("dinov2_vits14", url=f"{server}/weights.pth", progress=False)
    e = lock.read_lock()["dinov2_vits14"]
    assert e.sha256 == hashlib.sha256(PAYLOAD).hexdigest()
    assert e.source == f"{server}/weights.pth" and e.file == "dinov2_vits14_pretrain.pth"
    path = registry.local_path("dinov2_vits14")

    argv = ["weights", "fetch", "dinov2_vits14", "--url", f"{server}/other.pth", "--no-progress"]
    assert cli_main([*argv, "--force"]) == 1  # differs from the lock: not kept
    out = capsys.readouterr().out
    assert "sha256 mismatch" in out and "recorded in" in out and "--relock" in out
    assert path.read_bytes() == PAYLOAD and lock.read_lock()["dinov2_vits14"] == e

    assert cli_main([*argv, "--force", "--relock"]) == 0  # accepted on purpose
    assert path.read_bytes() == OTHER
    assert lock.read_lock()["dinov2_vits14"].sha256 == hashlib.sha256(OTHER).hexdigest()
    assert registry.resolve("dinov2_vits14") == path


def test_fetch_of_a_present_file_verifies_it(server, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RARBOT_WEIGHTS_DIR", str(tmp_path))
    path = fetch("dino_vits8", url=f"{server}/weights.pth", progress=False)
    path.write_bytes(OTHER)
    with pytest.raises(WeightsError, match="differs from the"):
        fetch("dino_vits8", url=f"{server}/weights.pth", progress=False)


def test_fetch_cli_reports_mismatch_of_published_sha(server, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RARBOT_WEIGHTS_DIR", str(tmp_path))
    # CLIP's sha256 is published (in its URL): a different file must be rejected
    rc = cli_main(
        ["weights", "fetch", "clip_vitb32", "--url", f"{server}/weights.pth", "--no-progress"]
    )
    assert rc == 1
    assert "sha256 mismatch" in capsys.readouterr().out
    assert _leftovers(tmp_path) == []


def test_missing_weights_error_says_where_and_how(tmp_path, monkeypatch):
    monkeypatch.setenv("RARBOT_WEIGHTS_DIR", str(tmp_path / "wdir"))
    with pytest.raises(WeightsError) as err:
        registry.resolve("dino_vits16")
    msg = str(err.value)
    assert str(tmp_path / "wdir" / "dino_deitsmall16_pretrain.pth") in msg
    assert "rarbot weights fetch dino_vits16" in msg and "RARBOT_WEIGHTS_DIR" in msg


def test_build_encoder_with_official_weights_missing(tmp_path, monkeypatch):
    from rarbot.retrieval.registry import build_encoder

    monkeypatch.setenv("RARBOT_WEIGHTS_DIR", str(tmp_path))
    with pytest.raises(WeightsError, match="rarbot weights fetch r3m_rn50"):
        build_encoder("r3m_rn50", weights="official")


def test_weights_list_cli(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RARBOT_WEIGHTS_DIR", str(tmp_path))
    assert cli_main(["weights", "list"]) == 0
    out = capsys.readouterr().out
    for name in registry.WEIGHTS:
        assert name in out
    assert "40d365715913c9da98579312b702a82c18be219cc2a73407c4526f58eba950af" in out


def test_registry_urls_are_official():
    for w in registry.WEIGHTS.values():
        assert w.url.startswith("https://"), w.name
        assert w.sha256 is None or len(w.sha256) == 64
    assert registry.WEIGHTS["clip_vitb32"].sha256 in registry.WEIGHTS["clip_vitb32"].url
    assert (
        registry.WEIGHTS["imagenet_rn50"].sha256_prefix
        in registry.WEIGHTS["imagenet_rn50"].filename
    )
