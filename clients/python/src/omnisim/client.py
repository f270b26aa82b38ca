"""The omnisim REST client: one method per route (``ROUTES``), ``wait`` for long jobs."""

from __future__ import annotations

import json as _json
import mimetypes
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple, Union
from urllib.parse import quote

import httpx

from . import sse
from .errors import OmnisimError
from .tables import columns_to, rows_to

__all__ = ["Client", "Progress", "ROUTES", "JOB_KINDS"]

DEFAULT_URL = "http://127.0.0.1:8080"

#: Every route of the server's OpenAPI document (method, path template) and the client
#: method that calls it. ``tests/test_routes.py`` fails when the server serves a route
#: that is missing here, or when an entry names a route the server no longer has.
ROUTES: Dict[Tuple[str, str], str] = {
    ("GET", "/api/health"): "health",
    ("GET", "/api/openapi.json"): "openapi",
    # Scenarios and the catalogue
    ("GET", "/api/scenarios"): "scenarios",
    ("GET", "/api/scenarios/{name}"): "scenario",
    ("GET", "/api/robots"): "robots",
    ("GET", "/api/robots/{name}"): "robot",
    ("POST", "/api/robots/from-urdf"): "robot_from_urdf",
    ("GET", "/api/motors"): "motors",
    ("GET", "/api/motors/{name}"): "motor",
    # Runs
    ("POST", "/api/runs"): "create_run",
    ("GET", "/api/runs"): "list_runs",
    ("GET", "/api/runs/{id}"): "get_run",
    ("DELETE", "/api/runs/{id}"): "delete_run",
    ("POST", "/api/runs/{id}/cancel"): "cancel_run",
    ("GET", "/api/runs/{id}/events"): "run_events",
    ("GET", "/api/runs/{id}/series"): "run_series",
    ("GET", "/api/runs/{id}/figures/{name}"): "run_figure",
    # Comparisons
    ("POST", "/api/comparisons"): "create_comparison",
    ("GET", "/api/comparisons"): "list_comparisons",
    ("GET", "/api/comparisons/{id}"): "get_comparison",
    ("DELETE", "/api/comparisons/{id}"): "delete_comparison",
    ("GET", "/api/comparisons/{id}/figures/{name}"): "comparison_figure",
    # Experiments (measured logs)
    ("POST", "/api/experiments"): "upload_experiment",
    ("POST", "/api/experiments/preview"): "preview_experiment",
    ("GET", "/api/experiments"): "list_experiments",
    ("GET", "/api/experiments/{id}"): "get_experiment",
    ("DELETE", "/api/experiments/{id}"): "delete_experiment",
    ("GET", "/api/experiments/{id}/file"): "experiment_file",
    ("GET", "/api/experiments/{id}/series"): "experiment_series",
    ("GET", "/api/experiments/{id}/figures/{name}"): "experiment_figure",
    # Validations and paper C's Table 7
    ("POST", "/api/validations"): "create_validation",
    ("GET", "/api/validations"): "list_validations",
    ("GET", "/api/validations/{id}"): "get_validation",
    ("GET", "/api/validations/{id}/series"): "validation_series",
    ("GET", "/api/validations/{id}/figures/{name}"): "validation_figure",
    ("GET", "/api/reports/architectures"): "architectures_report",
    # Calibrations
    ("POST", "/api/calibrations"): "create_calibration",
    ("GET", "/api/calibrations"): "list_calibrations",
    ("GET", "/api/calibrations/{id}"): "get_calibration",
    ("DELETE", "/api/calibrations/{id}"): "delete_calibration",
    ("POST", "/api/calibrations/{id}/cancel"): "cancel_calibration",
    ("GET", "/api/calibrations/{id}/events"): "calibration_events",
    # Parameter sweeps
    ("POST", "/api/sweeps"): "create_sweep",
    ("GET", "/api/sweeps"): "list_sweeps",
    ("GET", "/api/sweeps/{id}"): "get_sweep",
    ("DELETE", "/api/sweeps/{id}"): "delete_sweep",
    ("POST", "/api/sweeps/{id}/cancel"): "cancel_sweep",
    ("GET", "/api/sweeps/{id}/table"): "sweep_table",
    # Long jobs: mode plans and voltage sweeps
    ("POST", "/api/mode-plans"): "create_mode_plan",
    ("GET", "/api/mode-plans"): "list_mode_plans",
    ("GET", "/api/mode-plans/{id}"): "get_mode_plan",
    ("POST", "/api/mode-plans/{id}/cancel"): "cancel_mode_plan",
    ("POST", "/api/plans/energy"): "create_energy_plan",
    ("GET", "/api/plans/energy/{id}"): "get_energy_plan",
    ("GET", "/api/plans/energy"): "list_energy_plans",
    ("DELETE", "/api/plans/energy/{id}"): "delete_energy_plan",
    ("GET", "/api/plans/energy/{id}/events"): "energy_plan_events",
    ("POST", "/api/voltage-sweeps"): "create_voltage_sweep",
    ("GET", "/api/voltage-sweeps/{id}"): "get_voltage_sweep",
    ("POST", "/api/voltage-sweeps/{id}/cancel"): "cancel_voltage_sweep",
    # Decisions, cost, sizing (papers A and B)
    ("POST", "/api/cost"): "cost",
    ("POST", "/api/decisions"): "decide",
    ("GET", "/api/decisions/system"): "decision_system",
    ("POST", "/api/sizing"): "sizing",
}

#: What ``Client.wait`` can follow: kind -> (GET path template, SSE path template or None).
JOB_KINDS: Dict[str, Tuple[str, Optional[str]]] = {
    "run": ("/api/runs/{id}", "/api/runs/{id}/events"),
    "calibration": ("/api/calibrations/{id}", "/api/calibrations/{id}/events"),
    "comparison": ("/api/comparisons/{id}", None),
    "sweep": ("/api/sweeps/{id}", None),
    "mode_plan": ("/api/mode-plans/{id}", None),
    "energy_plan": ("/api/plans/energy/{id}", None),
    "voltage_sweep": ("/api/voltage-sweeps/{id}", None),
}
_LONG_JOBS = ("mode_plan", "voltage_sweep")  # a finished one is its result: no `status`
_FINAL = ("done", "failed", "cancelled")

Id = Union[str, Mapping[str, Any]]
Json = Dict[str, Any]


@dataclass(frozen=True)
class Progress:
    """What ``wait`` reports: the job's kind, id and status, its progress as a fraction
    (``None`` when the job gives none, e.g. a calibration, whose ``data`` has
    ``iteration`` and ``cost``), and the event's or the polled object's data."""

    kind: str
    id: str
    status: str
    fraction: Optional[float]
    data: Json = field(repr=False)


ProgressArg = Union[None, bool, Callable[[Progress], Any]]


def _id(obj: Id) -> str:
    """An id, or the ``id`` of an object the API returned."""
    if isinstance(obj, Mapping):
        return str(obj["id"])
    return str(obj)


def _seg(value: Any) -> str:
    return quote(str(value), safe="")


def _drop_none(fields: Mapping[str, Any]) -> Json:
    return {k: v for k, v in fields.items() if v is not None}


def _body(base: Optional[Mapping[str, Any]], fields: Mapping[str, Any]) -> Json:
    body = dict(base or {})
    body.update(_drop_none(fields))
    return body


def _query_value(value: Any) -> Any:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return ",".join(str(v) for v in value)
    if isinstance(value, Mapping):
        return _json.dumps(value)
    return value


def _params(params: Optional[Mapping[str, Any]]) -> Optional[Json]:
    if not params:
        return None
    return {k: _query_value(v) for k, v in params.items() if v is not None}


def _error_of(response: httpx.Response) -> OmnisimError:
    retry_after: Optional[float] = None
    if "retry-after" in response.headers:
        try:
            retry_after = float(response.headers["retry-after"])
        except ValueError:
            pass
    try:
        body = response.json()
        if response.status_code == 503 and isinstance(body, dict) and "integrity" in body:
            # A degraded health answer: the health itself, not an error object.
            return OmnisimError(
                503, "degraded", f"the server is degraded: db {body.get('db')}, "
                f"integrity {body.get('integrity')}", None, {"health": body}, retry_after
            )
        error = body["error"]
        details = error.get("details") or {}
        path = details.get("path") if isinstance(details, dict) else None
        return OmnisimError(
            response.status_code,
            str(error.get("code", f"http_{response.status_code}")),
            str(error.get("message", response.reason_phrase)),
            path,
            details if isinstance(details, dict) else {"value": details},
            retry_after,
        )
    except (ValueError, KeyError, TypeError, AttributeError):
        text = response.text.strip()[:300] or response.reason_phrase
        return OmnisimError(
            response.status_code, f"http_{response.status_code}", text, None, None, retry_after
        )


def _is_dataframe(obj: Any) -> bool:
    return type(obj).__module__.split(".")[0] == "pandas" and hasattr(obj, "to_csv")


def _upload_file(data: Any, filename: Optional[str]) -> Tuple[str, bytes, str]:
    """(file name, bytes, content type) of a log given as a path, bytes, a file or a DataFrame."""
    if _is_dataframe(data):
        index = data.index.name is not None  # a named index (time_s) is a column of the log
        content = data.to_csv(index=index).encode("utf-8")
        return filename or "dataframe.csv", content, "text/csv"
    if isinstance(data, (bytes, bytearray, memoryview)):
        return filename or "log", bytes(data), "application/octet-stream"
    if isinstance(data, str) and "\n" in data:
        raise TypeError("a str is a log's path; give the log's text as bytes (text.encode())")
    if isinstance(data, (str, os.PathLike)):
        path = Path(data)
        name = filename or path.name
        kind = mimetypes.guess_type(name)[0] or "application/octet-stream"
        return name, path.read_bytes(), kind
    if hasattr(data, "read"):
        content = data.read()
        if isinstance(content, str):
            content = content.encode("utf-8")
        name = filename or os.path.basename(str(getattr(data, "name", "log")))
        return name, content, "application/octet-stream"
    raise TypeError(
        "a log is a path (str or os.PathLike), bytes, a binary file or a pandas DataFrame, "
        f"not {type(data).__name__}"
    )


class _Reporter:
    """Sends progress to a callback, to tqdm (``progress=True``), or nowhere."""

    def __init__(self, progress: ProgressArg) -> None:
        self.callback: Optional[Callable[[Progress], Any]] = None
        self.tqdm: Any = None
        self.bar: Any = None
        self.last_line = ""
        if callable(progress):
            self.callback = progress
        elif progress:
            try:
                from tqdm.auto import tqdm
            except ImportError:
                self.callback = self._print
            else:
                self.tqdm = tqdm

    def __call__(self, report: Progress) -> None:
        if self.callback is not None:
            self.callback(report)
        if self.tqdm is None:
            return
        if self.bar is None:
            # A fraction is shown in %, a calibration's iterations as a count.
            total, unit = (100, "%") if report.fraction is not None else (None, "it")
            self.bar = self.tqdm(total=total, unit=unit, desc=f"{report.kind} {report.id[:13]}")
        if report.fraction is not None:
            self.bar.n = round(100 * report.fraction, 1)
        elif "iteration" in report.data:
            self.bar.n = report.data["iteration"]
        if isinstance(report.data.get("cost"), (int, float)):
            self.bar.set_postfix(cost=f"{report.data['cost']:.4g}", refresh=False)
        self.bar.refresh()

    def finish(self, report: Progress) -> None:
        if self.bar is not None:
            if self.bar.total == 100 and report.status == "done":
                self.bar.n = 100
            self.bar.set_postfix_str(report.status, refresh=False)
            self.bar.refresh()

    def _print(self, report: Progress) -> None:
        if report.fraction is not None:
            state = f"{100 * report.fraction:.0f}%"
        else:
            state = f"iteration {report.data.get('iteration', '?')}"
        line = f"{report.kind} {report.id}: {report.status} {state}"
        if line != self.last_line:
            print(line, file=sys.stderr)
            self.last_line = line

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class Client:
    """A client of one omnisim server.

    ``url`` defaults to ``$OMNISIM_URL``, else ``http://127.0.0.1:8080``; ``token`` (a
    bearer token, for a server started with tokens) to ``$OMNISIM_TOKEN``. ``timeout`` is
    each request's, in seconds. A 503 ``memory_busy`` (the server's shared memory budget
    is full for now) is sent again after its ``Retry-After`` (at most
    ``max_retry_wait`` seconds each), up to ``memory_retries`` times; then, as for any
    other error answer (a 408 ``body_too_slow`` included), ``OmnisimError`` is raised.
    Answers are the API's JSON as plain dicts and lists (API.md gives their fields).
    """

    def __init__(
        self,
        url: Optional[str] = None,
        token: Optional[str] = None,
        timeout: float = 30,
        *,
        transport: Optional[httpx.BaseTransport] = None,
        memory_retries: int = 3,
        max_retry_wait: float = 30.0,
    ) -> None:
        self.memory_retries = max(0, int(memory_retries))
        self.max_retry_wait = max(0.0, float(max_retry_wait))
        self.url = (url or os.environ.get("OMNISIM_URL") or DEFAULT_URL).rstrip("/")
        token = token if token is not None else os.environ.get("OMNISIM_TOKEN")
        self.timeout = timeout
        headers = {"user-agent": f"omnisim-python/{_version()}", "accept": "application/json"}
        if token:
            headers["authorization"] = f"Bearer {token}"
        self._http = httpx.Client(
            base_url=self.url, headers=headers, timeout=timeout, transport=transport
        )
        self._kinds: Dict[str, str] = {}  # ids this client saw -> their kind, for wait()

    def __repr__(self) -> str:
        return f"Client({self.url!r})"

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    # ------------------------------------------------------------------ plumbing

    def _request(
        self,
        method: str,
        path: str,
        *,
        params: Optional[Mapping[str, Any]] = None,
        json: Any = None,
        content: Optional[bytes] = None,
        files: Any = None,
        headers: Optional[Mapping[str, str]] = None,
        timeout: Any = httpx.USE_CLIENT_DEFAULT,
        expect: str = "json",
    ) -> Any:
        retries = 0
        while True:
            try:
                response = self._http.request(
                    method,
                    path,
                    params=_params(params),
                    json=json,
                    content=content,
                    files=files,
                    headers=headers,
                    timeout=timeout,
                )
            except httpx.TimeoutException as exc:
                raise OmnisimError(None, "timeout", f"{method} {path}: {exc or 'timed out'}") from exc
            except httpx.TransportError as exc:
                raise OmnisimError(
                    None, "connection_error", f"{method} {self.url}{path}: {exc}"
                ) from exc
            if response.status_code < 400:
                break
            error = _error_of(response)
            # The server's memory is taken by other work for now: the same request (its
            # body is bytes, sent whole again) gets room once that work ends.
            if error.status == 503 and error.code == "memory_busy":
                if retries < self.memory_retries:
                    retries += 1
                    wait = error.retry_after if error.retry_after is not None else 1.0
                    time.sleep(min(max(wait, 0.0), self.max_retry_wait))
                    continue
                if retries:
                    error.message += (
                        f" (still busy after {retries} retries; retry later, or ask the "
                        "server's operator for a larger --memory-budget-mb)"
                    )
            elif error.status == 408 and error.code == "body_too_slow":
                error.message += (
                    " (the request body reached the server slower than its minimum rate, "
                    "--min-body-rate; nothing was stored: send it again over a faster link)"
                )
            error.retries = retries
            raise error
        if expect == "json":
            return response.json() if response.content else None
        if expect == "bytes":
            return response.content
        if expect == "text":
            return response.text
        return None

    def _remember(self, answer: Any, kind: str) -> Any:
        if isinstance(answer, Mapping) and "id" in answer:
            if len(self._kinds) >= 10_000:
                self._kinds.pop(next(iter(self._kinds)))
            self._kinds[str(answer["id"])] = kind
        return answer

    def _series(self, path: str, params: Mapping[str, Any], as_: str) -> Any:
        if as_ == "csv":
            # Uncompressed: the server (0.1.0) cuts a run's streamed CSV short when it
            # compresses it on the first request (a panic in its stream); identity is whole.
            identity = {"accept-encoding": "identity"}
            params = {**params, "format": "csv"}
            return self._request("GET", path, params=params, headers=identity, expect="text")
        answer = self._request("GET", path, params=params)
        if as_ == "raw":
            return answer
        attrs = {k: v for k, v in answer.items() if k not in ("columns", "data")}
        return columns_to(answer["columns"], answer["data"], as_, attrs)

    def _figure(
        self,
        path: str,
        format: str,
        width_px: Optional[int],
        height_px: Optional[int],
        from_s: Optional[float],
        to_s: Optional[float],
        save_to: Union[None, str, os.PathLike],
    ) -> bytes:
        params = {
            "format": format,
            "width_px": width_px,
            "height_px": height_px,
            "from_s": from_s,
            "to_s": to_s,
        }
        image = self._request("GET", path, params=params, expect="bytes")
        if save_to is not None:
            Path(save_to).write_bytes(image)
        return image

    def _events(self, path: str, read_timeout: Optional[float] = None) -> Iterator[sse.Event]:
        timeout = httpx.Timeout(self.timeout, read=read_timeout)
        try:
            with self._http.stream(
                "GET", path, timeout=timeout, headers={"accept": "text/event-stream"}
            ) as response:
                if response.status_code >= 400:
                    response.read()
                    raise _error_of(response)
                yield from sse.parse(response.iter_lines())
        except httpx.TimeoutException as exc:
            raise OmnisimError(None, "timeout", f"GET {path}: no event in {read_timeout} s") from exc
        except httpx.TransportError as exc:
            raise OmnisimError(None, "connection_error", f"GET {self.url}{path}: {exc}") from exc

    @staticmethod
    def paginate(list_method: Callable[..., Json], **params: Any) -> Iterator[Json]:
        """Every item of a list route, following ``next_cursor``:
        ``for run in client.paginate(client.list_runs, status="done"): ...``."""
        cursor = params.pop("cursor", None)
        while True:
            page = list_method(cursor=cursor, **params)
            yield from page["items"]
            cursor = page.get("next_cursor")
            if not cursor:
                return

    # ------------------------------------------------------------------ service

    def health(self) -> Json:
        """``GET /api/health``: ``status`` (``ok`` or ``degraded``), ``version``, ``db``,
        ``integrity`` (the store's check: ``checking``, ``ok``, ``damaged: ...`` or
        ``not_checked``), ``store``, ``queue`` counts and ``memory`` (``{limit_bytes,
        used_bytes}`` of the shared memory budget). A degraded server answers 503 with the
        same fields: they are returned, not raised."""
        try:
            return self._request("GET", "/api/health")
        except OmnisimError as e:
            if e.status == 503 and isinstance(e.details.get("health"), dict):
                return e.details["health"]
            raise

    def integrity(self) -> str:
        """The store's integrity check, from ``health()``: ``checking``, ``ok``,
        ``damaged: ...`` or ``not_checked`` (PostgreSQL, an in-memory store)."""
        return str(self.health()["integrity"])

    def memory(self) -> Json:
        """The server's shared memory budget, from ``health()``: ``{limit_bytes,
        used_bytes, free_bytes}``."""
        memory = dict(self.health()["memory"])
        memory["free_bytes"] = max(0, int(memory["limit_bytes"]) - int(memory["used_bytes"]))
        return memory

    def openapi(self) -> Json:
        """``GET /api/openapi.json``: the OpenAPI document of every route."""
        return self._request("GET", "/api/openapi.json")

    # ------------------------------------------------------------------ scenarios, catalogue

    def scenarios(self) -> List[Json]:
        """``GET /api/scenarios``: ``[{name, title, robot, trajectory, source}]``."""
        return self._request("GET", "/api/scenarios")

    def scenario(self, name: str) -> Json:
        """``GET /api/scenarios/{name}``: robot and trajectory documents, options, notes."""
        return self._request("GET", f"/api/scenarios/{_seg(name)}")

    def robots(self) -> List[Json]:
        """``GET /api/robots``: the catalogue robots ``[{name, architecture, robot, sources, ...}]``."""
        return self._request("GET", "/api/robots")

    def robot(self, name: str) -> Json:
        """``GET /api/robots/{name}``: one catalogue robot."""
        return self._request("GET", f"/api/robots/{_seg(name)}")

    def robot_from_urdf(self, urdf: Union[str, bytes, "os.PathLike[str]"]) -> Json:
        """``POST /api/robots/from-urdf``: a robot document from a URDF (its XML text,
        bytes, or a path to it), ``{"robot", "to_fill": [paths], "guesses": [...]}``.
        Xacro is not expanded."""
        if isinstance(urdf, (bytes, bytearray)):
            xml = bytes(urdf)
        elif isinstance(urdf, str) and urdf.lstrip().startswith("<"):
            xml = urdf.encode("utf-8")
        else:
            xml = Path(urdf).read_bytes()
        headers = {"content-type": "application/xml"}
        return self._request("POST", "/api/robots/from-urdf", content=xml, headers=headers)

    def motors(self) -> List[Json]:
        """``GET /api/motors``: the catalogue motors and gearboxes."""
        return self._request("GET", "/api/motors")

    def motor(self, name: str) -> Json:
        """``GET /api/motors/{name}``: one catalogue motor."""
        return self._request("GET", f"/api/motors/{_seg(name)}")

    # ------------------------------------------------------------------ runs

    def create_run(
        self,
        scenario: Union[None, str, Mapping[str, Any]] = None,
        *,
        robot: Union[None, str, Mapping[str, Any]] = None,
        trajectory: Optional[Mapping[str, Any]] = None,
        model: Optional[str] = None,
        friction: Optional[str] = None,
        supply_v: Optional[float] = None,
        sample_hz: Optional[float] = None,
        mode: Optional[str] = None,
        label: Optional[str] = None,
        dynamic: Optional[Mapping[str, Any]] = None,
        robot_overrides: Optional[Mapping[str, Any]] = None,
        **extra: Any,
    ) -> Json:
        """``POST /api/runs``: queue a simulation, ``{"id", "status": "queued"}``.

        ``scenario`` is a bundled scenario's name, or a whole run request (a dict) that
        the keyword arguments then amend. Follow it with ``wait``.
        """
        base = scenario if isinstance(scenario, Mapping) else {"scenario": scenario}
        body = _body(
            base,
            dict(
                robot=robot,
                trajectory=trajectory,
                model=model,
                friction=friction,
                supply_v=supply_v,
                sample_hz=sample_hz,
                mode=mode,
                label=label,
                dynamic=dynamic,
                robot_overrides=robot_overrides,
                **extra,
            ),
        )
        body = _drop_none(body)
        return self._remember(self._request("POST", "/api/runs", json=body), "run")

    def list_runs(
        self,
        status: Optional[str] = None,
        label: Optional[str] = None,
        limit: Optional[int] = None,
        cursor: Optional[str] = None,
        sweeps: Optional[str] = None,
    ) -> Json:
        """``GET /api/runs``: one page ``{"items", "next_cursor"}``, newest first.
        ``sweeps``: ``include`` (the server's default), ``exclude`` or ``only`` the runs of
        parameter sweeps."""
        params = dict(status=status, label=label, limit=limit, cursor=cursor, sweeps=sweeps)
        return self._request("GET", "/api/runs", params=params)

    def get_run(self, run_id: Id) -> Json:
        """``GET /api/runs/{id}``: status, progress, request, error, summary, result."""
        return self._remember(self._request("GET", f"/api/runs/{_seg(_id(run_id))}"), "run")

    def delete_run(self, run_id: Id) -> None:
        """``DELETE /api/runs/{id}`` (409 while it runs, or when it belongs to a comparison)."""
        self._request("DELETE", f"/api/runs/{_seg(_id(run_id))}", expect="none")

    def cancel_run(self, run_id: Id) -> Json:
        """``POST /api/runs/{id}/cancel`` (409 once it has finished)."""
        return self._request("POST", f"/api/runs/{_seg(_id(run_id))}/cancel")

    def run_events(self, run_id: Id) -> Iterator[sse.Event]:
        """``GET /api/runs/{id}/events``: the raw SSE events of one connection
        (``event.json()`` parses the data). ``wait`` is the reconnecting way to follow."""
        return self._events(f"/api/runs/{_seg(_id(run_id))}/events")

    def run_series(
        self,
        run_id: Id,
        columns: Optional[Sequence[str]] = None,
        *,
        max_points: Optional[int] = None,
        from_s: Optional[float] = None,
        to_s: Optional[float] = None,
        as_: str = "auto",
    ) -> Any:
        """``GET /api/runs/{id}/series``: a finished run's time series.

        ``columns`` (e.g. ``["t_s", "p_w", "e_j"]``) keeps only those; ``max_points``
        downsamples keeping peaks; ``from_s``/``to_s`` a window. ``as_``: ``"auto"``
        (a pandas DataFrame when pandas is installed, else a dict of numpy arrays, else
        a dict of lists), ``"pandas"``, ``"numpy"``, ``"lists"``, ``"raw"`` (the JSON
        answer) or ``"csv"`` (the CSV text; not with ``columns``). A DataFrame's
        ``attrs`` hold ``samples``, ``total_samples`` and ``downsampled``.
        """
        params = dict(columns=columns, max_points=max_points, from_s=from_s, to_s=to_s)
        return self._series(f"/api/runs/{_seg(_id(run_id))}/series", params, as_)

    def run_figure(
        self,
        run_id: Id,
        name: str,
        *,
        format: str = "svg",
        width_px: Optional[int] = None,
        height_px: Optional[int] = None,
        from_s: Optional[float] = None,
        to_s: Optional[float] = None,
        save_to: Union[None, str, os.PathLike] = None,
    ) -> bytes:
        """``GET /api/runs/{id}/figures/{name}`` (``path``, ``currents``, ``power``,
        ``energy``, ``wheel_speeds``, ``torques``): SVG or PNG bytes, also written to
        ``save_to`` when given."""
        path = f"/api/runs/{_seg(_id(run_id))}/figures/{_seg(name)}"
        return self._figure(path, format, width_px, height_px, from_s, to_s, save_to)

    # ------------------------------------------------------------------ comparisons

    def create_comparison(
        self,
        robots: Sequence[Union[str, Mapping[str, Any]]],
        scenario: Optional[str] = None,
        *,
        trajectory: Optional[Mapping[str, Any]] = None,
        modes: Optional[Sequence[str]] = None,
        supply_v: Optional[float] = None,
        model: Optional[str] = None,
        friction: Optional[str] = None,
        sample_hz: Optional[float] = None,
        label: Optional[str] = None,
    ) -> Json:
        """``POST /api/comparisons``: one run per (robot, mode), ``{"id", "runs": [ids]}``.
        ``robots`` are robot documents or scenario names; the trajectory is ``scenario``'s
        or ``trajectory``. ``wait`` gives the finished table."""
        body = _drop_none(
            dict(
                robots=list(robots),
                scenario=scenario,
                trajectory=trajectory,
                modes=list(modes) if modes is not None else None,
                supply_v=supply_v,
                model=model,
                friction=friction,
                sample_hz=sample_hz,
                label=label,
            )
        )
        answer = self._remember(self._request("POST", "/api/comparisons", json=body), "comparison")
        for run_id in answer.get("runs", []):
            self._kinds[str(run_id)] = "run"
        return answer

    def list_comparisons(self, limit: Optional[int] = None, cursor: Optional[str] = None) -> Json:
        """``GET /api/comparisons``: one page ``{"items", "next_cursor"}``, newest first."""
        return self._request("GET", "/api/comparisons", params=dict(limit=limit, cursor=cursor))

    def get_comparison(self, comparison_id: Id) -> Json:
        """``GET /api/comparisons/{id}``: status, rows (one per run) and ``reduction_pct``."""
        path = f"/api/comparisons/{_seg(_id(comparison_id))}"
        return self._remember(self._request("GET", path), "comparison")

    def delete_comparison(self, comparison_id: Id) -> None:
        """``DELETE /api/comparisons/{id}``: the comparison and its runs."""
        path = f"/api/comparisons/{_seg(_id(comparison_id))}"
        self._request("DELETE", path, expect="none")

    def comparison_figure(
        self,
        comparison_id: Id,
        name: str,
        *,
        format: str = "svg",
        width_px: Optional[int] = None,
        height_px: Optional[int] = None,
        from_s: Optional[float] = None,
        to_s: Optional[float] = None,
        save_to: Union[None, str, os.PathLike] = None,
    ) -> bytes:
        """``GET /api/comparisons/{id}/figures/{name}`` (``power``, ``currents``, ``energy``, ``path``)."""
        path = f"/api/comparisons/{_seg(_id(comparison_id))}/figures/{_seg(name)}"
        return self._figure(path, format, width_px, height_px, from_s, to_s, save_to)

    # ------------------------------------------------------------------ experiments

    def _log_request(
        self, path: str, data: Any, filename: Optional[str], options: Mapping[str, Any]
    ) -> Json:
        name, content, content_type = _upload_file(data, filename)
        meta = _drop_none(options)
        files: List[Tuple[str, Any]] = [("file", (name, content, content_type))]
        if meta:
            files.append(("meta", (None, _json.dumps(meta), "application/json")))
        return self._request("POST", path, files=files)

    def upload_experiment(
        self,
        data: Any,
        *,
        name: Optional[str] = None,
        robot: Optional[str] = None,
        scenario: Optional[str] = None,
        supply_v: Optional[float] = None,
        columns: Optional[Mapping[str, str]] = None,
        current_unit: Optional[str] = None,
        time_unit: Optional[str] = None,
        header_rows: Optional[int] = None,
        skip_rows: Optional[int] = None,
        sample_hz: Optional[float] = None,
        filename: Optional[str] = None,
    ) -> Json:
        """``POST /api/experiments``: store a measured log, 201 ``{"id", "samples",
        "duration_s", "columns", "warnings", ...}``.

        ``data`` is a path, bytes, a binary file or a pandas DataFrame (sent as CSV; a
        named index is a column). Any format the server reads (CSV, ROS bags, MCAP,
        ULog, JSON, gzip) is detected by its bytes. ``columns`` maps roles to headers
        (``{"time": "t [ms]", "M1": "I1"}``); the other options are API.md's."""
        options = dict(
            name=name,
            robot=robot,
            scenario=scenario,
            supply_v=supply_v,
            columns=columns,
            current_unit=current_unit,
            time_unit=time_unit,
            header_rows=header_rows,
            skip_rows=skip_rows,
            sample_hz=sample_hz,
        )
        return self._log_request("/api/experiments", data, filename, options)

    def preview_experiment(
        self,
        data: Any,
        *,
        robot: Optional[str] = None,
        scenario: Optional[str] = None,
        columns: Optional[Mapping[str, str]] = None,
        current_unit: Optional[str] = None,
        time_unit: Optional[str] = None,
        header_rows: Optional[int] = None,
        skip_rows: Optional[int] = None,
        sample_hz: Optional[float] = None,
        filename: Optional[str] = None,
    ) -> Json:
        """``POST /api/experiments/preview``: what an upload of ``data`` would read
        (columns, units, format, topics, first rows, warnings); stores nothing."""
        options = dict(
            robot=robot,
            scenario=scenario,
            columns=columns,
            current_unit=current_unit,
            time_unit=time_unit,
            header_rows=header_rows,
            skip_rows=skip_rows,
            sample_hz=sample_hz,
        )
        return self._log_request("/api/experiments/preview", data, filename, options)

    def list_experiments(self, limit: Optional[int] = None, cursor: Optional[str] = None) -> Json:
        """``GET /api/experiments``: one page ``{"items", "next_cursor"}``, newest first."""
        return self._request("GET", "/api/experiments", params=dict(limit=limit, cursor=cursor))

    def get_experiment(self, experiment_id: Id) -> Json:
        """``GET /api/experiments/{id}``."""
        return self._request("GET", f"/api/experiments/{_seg(_id(experiment_id))}")

    def delete_experiment(self, experiment_id: Id, cascade: bool = False) -> None:
        """``DELETE /api/experiments/{id}`` (409 ``experiment_in_use`` while validations
        use it, unless ``cascade``)."""
        params = {"cascade": True} if cascade else None
        path = f"/api/experiments/{_seg(_id(experiment_id))}"
        self._request("DELETE", path, params=params, expect="none")

    def experiment_file(self, experiment_id: Id) -> bytes:
        """``GET /api/experiments/{id}/file``: the uploaded bytes."""
        path = f"/api/experiments/{_seg(_id(experiment_id))}/file"
        return self._request("GET", path, expect="bytes")

    def experiment_series(
        self,
        experiment_id: Id,
        *,
        max_points: Optional[int] = None,
        from_s: Optional[float] = None,
        to_s: Optional[float] = None,
        kept_columns: Optional[bool] = None,
        as_: str = "auto",
    ) -> Any:
        """``GET /api/experiments/{id}/series``: the parsed log in SI units (``t_s``,
        ``M1_a``.., ``total_a``, ``voltage_v``; ``kept_columns`` adds the other numeric
        columns). ``as_`` as for ``run_series``."""
        params = dict(max_points=max_points, from_s=from_s, to_s=to_s, kept_columns=kept_columns)
        return self._series(f"/api/experiments/{_seg(_id(experiment_id))}/series", params, as_)

    def experiment_figure(
        self,
        experiment_id: Id,
        name: str = "currents",
        *,
        format: str = "svg",
        width_px: Optional[int] = None,
        height_px: Optional[int] = None,
        from_s: Optional[float] = None,
        to_s: Optional[float] = None,
        save_to: Union[None, str, os.PathLike] = None,
    ) -> bytes:
        """``GET /api/experiments/{id}/figures/{name}`` (``currents``)."""
        path = f"/api/experiments/{_seg(_id(experiment_id))}/figures/{_seg(name)}"
        return self._figure(path, format, width_px, height_px, from_s, to_s, save_to)

    # ------------------------------------------------------------------ validations

    def create_validation(
        self,
        run_id: Id,
        experiment_id: Id,
        options: Optional[Mapping[str, Any]] = None,
        **option_fields: Any,
    ) -> Json:
        """``POST /api/validations``: compare a finished run with a stored log, 201
        ``{"id", "lag_s", "overlap_s", "motors": [...], "total": {...}, ...}``.
        Options (``max_lag_s``, ``remove_offset``, ``filter_window_s``, ``supply_v``,
        ``current_sign``, ``motor_map``, ...) as a dict or keywords."""
        body: Json = {"run_id": _id(run_id), "experiment_id": _id(experiment_id)}
        merged = _body(options, option_fields)
        if merged:
            body["options"] = merged
        return self._request("POST", "/api/validations", json=body)

    def list_validations(self, limit: Optional[int] = None, cursor: Optional[str] = None) -> Json:
        """``GET /api/validations``: one page ``{"items", "next_cursor"}``, newest first."""
        return self._request("GET", "/api/validations", params=dict(limit=limit, cursor=cursor))

    def get_validation(self, validation_id: Id) -> Json:
        """``GET /api/validations/{id}``: the validation as it was created."""
        return self._request("GET", f"/api/validations/{_seg(_id(validation_id))}")

    def validation_series(
        self,
        validation_id: Id,
        *,
        max_points: Optional[int] = None,
        from_s: Optional[float] = None,
        to_s: Optional[float] = None,
        as_: str = "auto",
    ) -> Any:
        """``GET /api/validations/{id}/series``: the measured and simulated currents
        compared (``t_s``, ``M1_measured_a``, ``M1_simulated_a``, ..., totals)."""
        params = dict(max_points=max_points, from_s=from_s, to_s=to_s)
        return self._series(f"/api/validations/{_seg(_id(validation_id))}/series", params, as_)

    def validation_figure(
        self,
        validation_id: Id,
        name: str = "currents",
        *,
        format: str = "svg",
        width_px: Optional[int] = None,
        height_px: Optional[int] = None,
        from_s: Optional[float] = None,
        to_s: Optional[float] = None,
        save_to: Union[None, str, os.PathLike] = None,
    ) -> bytes:
        """``GET /api/validations/{id}/figures/{name}`` (``currents``, ``total``)."""
        path = f"/api/validations/{_seg(_id(validation_id))}/figures/{_seg(name)}"
        return self._figure(path, format, width_px, height_px, from_s, to_s, save_to)

    def architectures_report(self, validations: Sequence[Id]) -> Json:
        """``GET /api/reports/architectures?validations=A,B,...`` (two or more): paper C
        Table 7, measured and simulated power per validation and the reduction."""
        params = {"validations": [_id(v) for v in validations]}
        return self._request("GET", "/api/reports/architectures", params=params)

    # ------------------------------------------------------------------ calibrations

    def create_calibration(
        self,
        request: Optional[Mapping[str, Any]] = None,
        *,
        cases: Optional[Sequence[Mapping[str, Any]]] = None,
        parameters: Optional[Sequence[Mapping[str, Any]]] = None,
        objective: Union[None, str, Mapping[str, float]] = None,
        ties: Optional[Sequence[str]] = None,
        model: Optional[str] = None,
        friction: Optional[str] = None,
        options: Optional[Mapping[str, Any]] = None,
        label: Optional[str] = None,
    ) -> Json:
        """``POST /api/calibrations``: queue a fit, ``{"id", "status": "queued"}``.
        Give the whole request as a dict, or its fields (``cases``, ``parameters``,
        ``objective`` ``"waveform"`` | ``"means"`` | weights, ...). Follow it with ``wait``."""
        body = _body(
            request,
            dict(
                cases=list(cases) if cases is not None else None,
                parameters=list(parameters) if parameters is not None else None,
                objective=objective,
                ties=list(ties) if ties is not None else None,
                model=model,
                friction=friction,
                options=options,
                label=label,
            ),
        )
        return self._remember(self._request("POST", "/api/calibrations", json=body), "calibration")

    def list_calibrations(self, limit: Optional[int] = None, cursor: Optional[str] = None) -> Json:
        """``GET /api/calibrations``: one page ``{"items", "next_cursor"}``, newest first."""
        return self._request("GET", "/api/calibrations", params=dict(limit=limit, cursor=cursor))

    def get_calibration(self, calibration_id: Id) -> Json:
        """``GET /api/calibrations/{id}``: status, progress and, when done, the fitted
        ``parameters`` (value, std_error, ci95, at_bound, ...), ``verdict``, ``cases``."""
        path = f"/api/calibrations/{_seg(_id(calibration_id))}"
        return self._remember(self._request("GET", path), "calibration")

    def delete_calibration(self, calibration_id: Id) -> None:
        """``DELETE /api/calibrations/{id}`` (409 while queued or running)."""
        path = f"/api/calibrations/{_seg(_id(calibration_id))}"
        self._request("DELETE", path, expect="none")

    def cancel_calibration(self, calibration_id: Id) -> Json:
        """``POST /api/calibrations/{id}/cancel`` (409 once finished)."""
        return self._request("POST", f"/api/calibrations/{_seg(_id(calibration_id))}/cancel")

    def calibration_events(self, calibration_id: Id) -> Iterator[sse.Event]:
        """``GET /api/calibrations/{id}/events``: the raw SSE events of one connection."""
        return self._events(f"/api/calibrations/{_seg(_id(calibration_id))}/events")

    # ------------------------------------------------------------------ parameter sweeps

    def create_sweep(
        self,
        base: Union[str, Mapping[str, Any]],
        grid: Optional[Mapping[str, Sequence[Any]]] = None,
        *,
        random: Optional[Mapping[str, Any]] = None,
        store_series: Optional[bool] = None,
        label: Optional[str] = None,
    ) -> Json:
        """``POST /api/sweeps``: one run per grid point (``{"robot.mass_kg": [20, 25]}``)
        or ``random={"n", "ranges": {path: [lo, hi]}, "seed"}``; ``base`` is a run
        request or a scenario name. ``{"id", "runs": n, "status"}``."""
        if isinstance(base, str):
            base = {"scenario": base}
        body = _drop_none(
            dict(base=dict(base), grid=grid, random=random, store_series=store_series, label=label)
        )
        return self._remember(self._request("POST", "/api/sweeps", json=body), "sweep")

    def list_sweeps(self, limit: Optional[int] = None, cursor: Optional[str] = None) -> Json:
        """``GET /api/sweeps``: one page ``{"items", "next_cursor"}`` (without rows)."""
        return self._request("GET", "/api/sweeps", params=dict(limit=limit, cursor=cursor))

    def get_sweep(self, sweep_id: Id, rows: bool = True) -> Json:
        """``GET /api/sweeps/{id}``: status, progress, counts and (unless ``rows=False``)
        one row per run ``{"run_id", "status", "values", "summary"}``."""
        params = None if rows else {"rows": False}
        path = f"/api/sweeps/{_seg(_id(sweep_id))}"
        return self._remember(self._request("GET", path, params=params), "sweep")

    def delete_sweep(self, sweep_id: Id) -> None:
        """``DELETE /api/sweeps/{id}``: the sweep, its runs and their series."""
        self._request("DELETE", f"/api/sweeps/{_seg(_id(sweep_id))}", expect="none")

    def cancel_sweep(self, sweep_id: Id) -> Json:
        """``POST /api/sweeps/{id}/cancel`` (409 ``sweep_finished`` when nothing is left)."""
        return self._request("POST", f"/api/sweeps/{_seg(_id(sweep_id))}/cancel")

    def sweep_table(self, sweep_id: Id, as_: str = "auto") -> Any:
        """``GET /api/sweeps/{id}/table``: one row per run (``run_id``, ``status``, the
        swept paths, the summary's numbers), as a DataFrame (``as_`` as for
        ``run_series``; ``"raw"`` is ``{"columns", "rows"}``, ``"csv"`` the text)."""
        path = f"/api/sweeps/{_seg(_id(sweep_id))}/table"
        if as_ == "csv":
            return self._request("GET", path, params={"format": "csv"}, expect="text")
        answer = self._request("GET", path)
        if as_ == "raw":
            return answer
        return rows_to(answer["columns"], answer["rows"], as_)

    # ------------------------------------------------------------------ mode plans, voltage sweeps

    def _long_job(
        self, path: str, body: Json, wait: bool, timeout: Optional[float], kind: str
    ) -> Json:
        if not wait:
            answer = self._request("POST", path, params={"wait": False}, json=body)
            return self._remember(answer, kind)
        # The server answers when the job is done (a disconnect cancels it).
        read = httpx.Timeout(self.timeout, read=timeout)
        return self._remember(self._request("POST", path, json=body, timeout=read), kind)

    def create_mode_plan(
        self,
        scenario: Optional[str] = None,
        *,
        precision: float,
        maneuverability: float,
        robot: Optional[Mapping[str, Any]] = None,
        trajectory: Optional[Mapping[str, Any]] = None,
        margin: Optional[float] = None,
        friction: Optional[str] = None,
        weights: Optional[Mapping[str, float]] = None,
        system: Optional[Mapping[str, Any]] = None,
        sample_hz: Optional[float] = None,
        supply_v: Optional[float] = None,
        wait: bool = True,
        timeout: Optional[float] = None,
    ) -> Json:
        """``POST /api/mode-plans``: the driving mode per segment (paper B).

        With ``wait`` (default) the server answers with the plan once computed (no
        read timeout unless ``timeout``); with ``wait=False`` at once
        ``{"id", "status": "queued"}``, to follow with ``client.wait``."""
        body = _drop_none(
            dict(
                scenario=scenario,
                robot=robot,
                trajectory=trajectory,
                precision=precision,
                maneuverability=maneuverability,
                margin=margin,
                friction=friction,
                weights=weights,
                system=system,
                sample_hz=sample_hz,
                supply_v=supply_v,
            )
        )
        return self._long_job("/api/mode-plans", body, wait, timeout, "mode_plan")

    def create_energy_plan(
        self,
        scenario: Optional[str] = None,
        *,
        robot: Optional[Union[str, Mapping[str, Any]]] = None,
        path: Optional[Mapping[str, Any]] = None,
        limits: Optional[Mapping[str, Any]] = None,
        time_s: Optional[float] = None,
        front_points: Optional[int] = None,
        friction: Optional[str] = None,
        sample_hz: Optional[float] = None,
        dynamic_check: Optional[bool] = None,
        wait: bool = True,
        timeout: Optional[float] = None,
    ) -> Json:
        """``POST /api/plans/energy``: the least bus energy on a path within a time, the
        profile that reaches it, T* and the energy-time front (MODEL.md 11)."""
        body = _drop_none(
            dict(
                scenario=scenario,
                robot=robot,
                path=path,
                limits=limits,
                time_s=time_s,
                front=None if front_points is None else {"points": front_points},
                friction=friction,
                sample_hz=sample_hz,
                dynamic_check=dynamic_check,
            )
        )
        return self._long_job("/api/plans/energy", body, wait, timeout, "energy_plan")

    def get_energy_plan(self, plan_id: Id) -> Json:
        """``GET /api/plans/energy/{id}``: the plan, or its status and progress before."""
        return self._request("GET", f"/api/plans/energy/{_seg(_id(plan_id))}")

    def list_energy_plans(self, limit: Optional[int] = None, cursor: Optional[str] = None) -> Json:
        """``GET /api/plans/energy``: one page ``{"items", "next_cursor"}`` of stored energy
        plans, newest first."""
        return self._request("GET", "/api/plans/energy", params=dict(limit=limit, cursor=cursor))

    def delete_energy_plan(self, plan_id: Id) -> Optional[Json]:
        """``DELETE /api/plans/energy/{id}``: cancels a queued or running plan (its
        ``{id, status}``), deletes an ended one (None)."""
        return self._request("DELETE", f"/api/plans/energy/{_seg(_id(plan_id))}")

    def energy_plan_events(self, plan_id: Id) -> Iterator[sse.Event]:
        """``GET /api/plans/energy/{id}/events``: the raw SSE events of one connection
        (``progress``, then ``done``, ``failed`` or ``cancelled``)."""
        return self._events(f"/api/plans/energy/{_seg(_id(plan_id))}/events")

    def list_mode_plans(self, limit: Optional[int] = None, cursor: Optional[str] = None) -> Json:
        """``GET /api/mode-plans``: one page ``{"items", "next_cursor"}`` of stored mode
        plans, newest first (each ``{id, status, created_at, precision, maneuverability,
        architecture, segments}``)."""
        return self._request("GET", "/api/mode-plans", params=dict(limit=limit, cursor=cursor))

    def get_mode_plan(self, plan_id: Id) -> Json:
        """``GET /api/mode-plans/{id}``: the plan, or its status and progress before."""
        return self._request("GET", f"/api/mode-plans/{_seg(_id(plan_id))}")

    def cancel_mode_plan(self, plan_id: Id) -> Json:
        """``POST /api/mode-plans/{id}/cancel`` (409 once it ended)."""
        return self._request("POST", f"/api/mode-plans/{_seg(_id(plan_id))}/cancel")

    def create_voltage_sweep(
        self,
        voltages_v: Sequence[float],
        scenarios: Optional[Sequence[str]] = None,
        *,
        robot: Optional[Mapping[str, Any]] = None,
        trajectory: Optional[Mapping[str, Any]] = None,
        friction: Optional[str] = None,
        sample_hz: Optional[float] = None,
        dynamic: Optional[Mapping[str, Any]] = None,
        wait: bool = True,
        timeout: Optional[float] = None,
    ) -> Json:
        """``POST /api/voltage-sweeps``: every motion (``scenarios``, or one ``robot`` and
        ``trajectory``) at every voltage, dynamic model: ``{"id", "motions": [{"motion",
        "points": [...]}]}``. ``wait`` as for ``create_mode_plan``."""
        body = _drop_none(
            dict(
                voltages_v=list(voltages_v),
                scenarios=list(scenarios) if scenarios is not None else None,
                robot=robot,
                trajectory=trajectory,
                friction=friction,
                sample_hz=sample_hz,
                dynamic=dynamic,
            )
        )
        return self._long_job("/api/voltage-sweeps", body, wait, timeout, "voltage_sweep")

    def get_voltage_sweep(self, sweep_id: Id) -> Json:
        """``GET /api/voltage-sweeps/{id}``: the sweep, or its status and progress before."""
        return self._request("GET", f"/api/voltage-sweeps/{_seg(_id(sweep_id))}")

    def cancel_voltage_sweep(self, sweep_id: Id) -> Json:
        """``POST /api/voltage-sweeps/{id}/cancel`` (409 once it ended)."""
        return self._request("POST", f"/api/voltage-sweeps/{_seg(_id(sweep_id))}/cancel")

    # ------------------------------------------------------------------ decisions, cost, sizing

    def cost(
        self,
        run_id: Id,
        weights: Optional[Mapping[str, float]] = None,
        form: Optional[str] = None,
    ) -> Json:
        """``POST /api/cost``: paper B's cost of a finished run, ``{"value", "terms",
        "weights", "form"}`` (``form`` ``"integral"`` or ``"sample_sum"``)."""
        body = _drop_none(dict(run_id=_id(run_id), weights=weights, form=form))
        return self._request("POST", "/api/cost", json=body)

    def decide(
        self,
        precision: Optional[float] = None,
        energy: Optional[float] = None,
        maneuverability: Optional[float] = None,
        time: Optional[float] = None,
        *,
        system: Optional[Mapping[str, Any]] = None,
        margin: Optional[float] = None,
        inputs: Optional[Mapping[str, float]] = None,
    ) -> Json:
        """``POST /api/decisions``: the fuzzy decision, ``{"differential_drive",
        "omni_drive", "recommendation", "rules", ...}`` (inputs in [0, 1])."""
        body = _drop_none(
            dict(
                precision=precision,
                energy=energy,
                maneuverability=maneuverability,
                time=time,
                system=system,
                margin=margin,
                inputs=inputs,
            )
        )
        return self._request("POST", "/api/decisions", json=body)

    def decision_system(self) -> Json:
        """``GET /api/decisions/system``: paper B's fuzzy system as data."""
        return self._request("GET", "/api/decisions/system")

    def sizing(self, request: Optional[Mapping[str, Any]] = None, **fields: Any) -> Json:
        """``POST /api/sizing`` (``mass_kg``, ``wheel_mass_kg``, ``wheel_radius_m``,
        ``wheel_count``, ``accel_m_s2``, ``speed_m_s``, ``mu``): paper A's torque sizing."""
        return self._request("POST", "/api/sizing", json=_body(request, fields))

    # ------------------------------------------------------------------ waiting

    def wait(
        self,
        obj_or_id: Id,
        kind: Optional[str] = None,
        *,
        timeout: Optional[float] = 600,
        progress: ProgressArg = None,
        poll_interval: float = 0.5,
        check: bool = True,
    ) -> Json:
        """Wait for a run, calibration, comparison, sweep, mode plan or voltage sweep to
        finish and return its final object (what ``get_*`` gives).

        ``obj_or_id`` is what a ``create_*`` method returned, or an id. ``kind`` (one of
        ``JOB_KINDS``) defaults to the kind this client saw the id as, else ``"run"``.
        Runs and calibrations are followed over their SSE stream (reconnecting when it
        drops: the server sends the current progress first, so nothing is lost), falling
        back to polling every ``poll_interval`` s when the stream cannot be had; the
        others are polled. ``progress``: a callable given each ``Progress``, or ``True``
        for a tqdm bar (a line on stderr without tqdm). ``timeout`` (s, ``None`` for
        none) raises ``TimeoutError``. With ``check`` (default) a job that ends
        ``failed`` or ``cancelled`` raises ``OmnisimError`` (its ``result`` is the
        object); without, it is returned.
        """
        job_id = _id(obj_or_id)
        kind = kind or self._kinds.get(job_id, "run")
        if kind not in JOB_KINDS:
            raise ValueError(f"kind must be one of {', '.join(JOB_KINDS)} (not {kind!r})")
        deadline = None if timeout is None else time.monotonic() + timeout
        reporter = _Reporter(progress)
        try:
            result = None
            if JOB_KINDS[kind][1] is not None:
                result = self._follow(kind, job_id, deadline, reporter)
            if result is None:
                result = self._poll(kind, job_id, deadline, reporter, poll_interval)
            status = _status_of(kind, result)
            reporter.finish(_progress(kind, job_id, {**result, "status": status}))
        finally:
            reporter.close()
        if check and status != "done":
            error = result.get("error") or {}
            if not isinstance(error, Mapping):
                error = {"message": str(error)}
            details = error.get("details") or {}
            failure = OmnisimError(
                error.get("status"),
                str(error.get("code", status)),
                str(error.get("message", f"the {kind} {job_id} is {status}")),
                details.get("path") if isinstance(details, Mapping) else None,
                dict(details) if isinstance(details, Mapping) else None,
            )
            failure.result = result
            raise failure
        return result

    def _get_job(self, kind: str, job_id: str, final: bool = True) -> Json:
        path = JOB_KINDS[kind][0].format(id=_seg(job_id))
        params = {"rows": False} if kind == "sweep" and not final else None
        return self._request("GET", path, params=params)

    def _follow(self, kind: str, job_id: str, deadline: Optional[float], report: _Reporter) -> Optional[Json]:
        """The final object from the SSE stream, or None to fall back to polling."""
        path = JOB_KINDS[kind][1].format(id=_seg(job_id))  # type: ignore[union-attr]
        failures = 0
        while True:
            remaining = _remaining(deadline, kind, job_id)
            # Keep-alives come every 15 s: 40 s of silence is a dead connection.
            read = 40.0 if remaining is None else max(0.05, min(40.0, remaining))
            heard = False
            try:
                for event in self._events(path, read_timeout=read):
                    heard = True
                    if event.event in _FINAL:
                        return _json.loads(event.data)
                    if event.event == "progress":
                        report(_progress(kind, job_id, _json.loads(event.data)))
            except OmnisimError as exc:
                if exc.status is not None:
                    if exc.status < 500 and exc.status != 429:
                        raise  # 404 and the like: polling would say the same
                    return None  # an overloaded or restarting server: poll it instead
                failures += 1
                if failures < 3 and exc.code != "timeout":
                    time.sleep(0.2 * 2**failures)
            else:
                # The stream ended without a final event (a restarting server, a proxy):
                # reconnect; the server sends the current progress first.
                failures = 0 if heard else failures + 1
                time.sleep(0.1)
            if failures >= 3:
                return None

    def _poll(
        self,
        kind: str,
        job_id: str,
        deadline: Optional[float],
        report: _Reporter,
        interval: float,
    ) -> Json:
        while True:
            obj = self._get_job(kind, job_id, final=False)
            status = _status_of(kind, obj)
            if status in _FINAL:
                return self._get_job(kind, job_id) if kind == "sweep" else obj
            report(_progress(kind, job_id, obj))
            remaining = _remaining(deadline, kind, job_id)
            time.sleep(interval if remaining is None else max(0.0, min(interval, remaining)))


def _remaining(deadline: Optional[float], kind: str, job_id: str) -> Optional[float]:
    if deadline is None:
        return None
    remaining = deadline - time.monotonic()
    if remaining <= 0:
        raise TimeoutError(f"the {kind} {job_id} did not finish in time")
    return remaining


def _status_of(kind: str, obj: Mapping[str, Any]) -> str:
    if kind in _LONG_JOBS and "status" not in obj:
        return "done"  # a finished long job answers with its result alone
    return str(obj.get("status"))


def _progress(kind: str, job_id: str, data: Json) -> Progress:
    fraction: Optional[float] = None
    value = data.get("progress")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        fraction = float(value)
    elif kind == "comparison" and data.get("rows"):
        rows = data["rows"]
        fraction = sum(r.get("status") in _FINAL for r in rows) / len(rows)
    elif kind == "calibration" and isinstance(value, Mapping):
        data = {**data, **value}  # GET gives {progress: {iteration, cost, evaluations}}
    return Progress(kind, job_id, str(data.get("status", "")), fraction, data)


def _version() -> str:
    from . import __version__

    return __version__
