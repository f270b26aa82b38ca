"""The one exception the client raises."""

from __future__ import annotations

from typing import Any, Dict, Optional


class OmnisimError(Exception):
    """An error answer of the server, a failed job, or a server that cannot be reached.

    ``status`` is the HTTP status (``None`` when there was no answer, or for a job that
    failed after it was accepted), ``code`` the API's snake_case code
    (``invalid_field``, ``not_found``, ...), ``message`` its human sentence and ``path``
    its ``details.path`` (the JSON path of a bad field or the query parameter), when it
    gives one. ``details`` is the whole ``details`` object; ``retry_after`` the
    ``Retry-After`` header of a 429 or a 503 ``memory_busy``, in seconds (the client
    retries the latter itself, ``retries`` times, before it raises). Without an answer, ``code`` is
    ``connection_error`` or ``timeout``.
    """

    def __init__(
        self,
        status: Optional[int],
        code: str,
        message: str,
        path: Optional[str] = None,
        details: Optional[Dict[str, Any]] = None,
        retry_after: Optional[float] = None,
    ) -> None:
        super().__init__(status, code, message, path)
        self.status = status
        self.code = code
        self.message = message
        self.path = path
        self.details: Dict[str, Any] = details or {}
        self.retry_after = retry_after
        #: How many times the request was sent again before this answer (503
        #: ``memory_busy`` is retried after its ``Retry-After``).
        self.retries = 0
        #: For a job that ``Client.wait`` saw fail or be cancelled: its final object.
        self.result: Optional[Dict[str, Any]] = None

    def __str__(self) -> str:
        where = f" at {self.path}" if self.path else ""
        status = f"{self.status} " if self.status is not None else ""
        return f"{status}{self.code}{where}: {self.message}"

    def __repr__(self) -> str:
        return (
            f"OmnisimError(status={self.status!r}, code={self.code!r}, "
            f"message={self.message!r}, path={self.path!r})"
        )
