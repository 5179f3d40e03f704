"""
The Foxglove WebSocket protocol under both of its names, in front of the SDK's server.

The foxglove-sdk server (0.30) accepts only the subprotocol name ``foxglove.sdk.v1``;
Foxglove Studio 1.x (1.48, the app of this project's check), Lichtblick before 1.22 and
other clients of ``@foxglove/ws-protocol`` ask for ``foxglove.websocket.v1`` and insist
on getting it.  Foxglove states that the two are the same protocol under two names
(github.com/orgs/foxglove/discussions/1131).  ``SubprotocolProxy`` listens where the
bridge should, forwards every connection to the SDK's server on a loopback port, and in
the opening handshake only renames ``foxglove.websocket.v1`` to ``foxglove.sdk.v1`` in
the request and back in the response when the client asked for the old name; after the
handshake it passes the bytes unchanged both ways.  A client asking for
``foxglove.sdk.v1`` passes untouched.  Handshakes are bounded (16 kB, 10 s).
"""

import re
import socket
import threading
from typing import Set, Tuple

OLD_NAME = b'foxglove.websocket.v1'
NEW_NAME = b'foxglove.sdk.v1'
MAX_HEAD_BYTES = 16 * 1024
HANDSHAKE_TIMEOUT_S = 10.0
MAX_CONNECTIONS = 32
CHUNK_BYTES = 1 << 16
PROTOCOL_HEADER = re.compile(rb'^(sec-websocket-protocol:)([^\r\n]*)',
                             re.IGNORECASE | re.MULTILINE)


def rename_protocol(head: bytes, old: bytes, new: bytes) -> Tuple[bytes, bool]:
    """Return the HTTP head with ``old`` renamed ``new`` in Sec-WebSocket-Protocol."""
    renamed = False

    def replace(match: 're.Match[bytes]') -> bytes:
        nonlocal renamed
        names = [name.strip() for name in match.group(2).split(b',')]
        if old in names and new not in names:
            renamed = True
            names = [new if name == old else name for name in names]
        return match.group(1) + b' ' + b', '.join(names)

    return PROTOCOL_HEADER.sub(replace, head), renamed


def read_head(connection: socket.socket) -> Tuple[bytes, bytes]:
    """Read an HTTP head (to the blank line); return (head, bytes read past it)."""
    data = b''
    while b'\r\n\r\n' not in data:
        if len(data) > MAX_HEAD_BYTES:
            raise ConnectionError('HTTP head too long')
        chunk = connection.recv(4096)
        if not chunk:
            raise ConnectionError('closed during the handshake')
        data += chunk
    end = data.index(b'\r\n\r\n') + 4
    return data[:end], data[end:]


def _pipe(source: socket.socket, sink: socket.socket) -> None:
    """Copy bytes until either side closes; then close both."""
    try:
        while True:
            chunk = source.recv(CHUNK_BYTES)
            if not chunk:
                break
            sink.sendall(chunk)
    except OSError:
        pass
    finally:
        for side in (source, sink):
            try:
                side.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            side.close()


class SubprotocolProxy:
    """Accept clients on (host, port) for the server at 127.0.0.1:inner_port (see above)."""

    def __init__(self, host: str, port: int, inner_port: int) -> None:
        self.inner_port = inner_port
        self.listener = socket.create_server((host, port), reuse_port=False)
        self.port = self.listener.getsockname()[1]
        self._slots = threading.BoundedSemaphore(MAX_CONNECTIONS)
        self._open: Set[socket.socket] = set()
        self._stopped = threading.Event()
        threading.Thread(target=self._accept, name='ws-compat-accept', daemon=True).start()

    def _accept(self) -> None:
        while not self._stopped.is_set():
            try:
                client, _ = self.listener.accept()
            except OSError:
                return
            if not self._slots.acquire(blocking=False):
                client.close()  # too many connections at once
                continue
            threading.Thread(target=self._serve, args=(client,), daemon=True).start()

    def _serve(self, client: socket.socket) -> None:
        inner = None
        try:
            client.settimeout(HANDSHAKE_TIMEOUT_S)
            head, rest = read_head(client)
            head, renamed = rename_protocol(head, OLD_NAME, NEW_NAME)
            inner = socket.create_connection(('127.0.0.1', self.inner_port),
                                             timeout=HANDSHAKE_TIMEOUT_S)
            inner.sendall(head + rest)
            answer, early = read_head(inner)
            if renamed:
                answer, _ = rename_protocol(answer, NEW_NAME, OLD_NAME)
            client.sendall(answer + early)
            client.settimeout(None)
            inner.settimeout(None)
            self._open.update((client, inner))
            threading.Thread(target=_pipe, args=(inner, client), daemon=True).start()
            _pipe(client, inner)
        except OSError:
            pass
        finally:
            for side in (client, inner):
                if side is not None:
                    self._open.discard(side)
                    side.close()
            self._slots.release()

    def close(self) -> None:
        """Stop accepting and close every connection."""
        self._stopped.set()
        self.listener.close()
        for side in list(self._open):
            try:
                side.close()
            except OSError:
                pass
