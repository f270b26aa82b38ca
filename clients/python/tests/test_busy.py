"""503 memory_busy is retried after its Retry-After, a bounded number of times; 408
body_too_slow is raised at once with a clear message; the health fields (integrity, memory)
are exposed, also from a degraded server's 503. On a scripted transport, and the health
fields on the real server."""

import json

import httpx
import pytest

from omnisim import Client, OmnisimError

BUSY = {"error": {"code": "memory_busy", "message": "the server's memory budget is taken for now",
                  "details": {"needed_bytes": 100, "used_bytes": 90, "limit_bytes": 120}}}
SLOW = {"error": {"code": "body_too_slow", "message": "the request body came too slowly",
                  "details": {"min_bytes_per_s": 1024, "grace_s": 10}}}


def scripted(answers, **options):
    seen = []

    def handle(request):
        seen.append((request.method, request.url.path, request.read()))
        return answers.pop(0)

    client = Client("http://omnisim.test", transport=httpx.MockTransport(handle), **options)
    return client, seen


def busy(retry_after="2"):
    return httpx.Response(503, headers={"retry-after": retry_after}, json=BUSY)


@pytest.fixture
def slept(monkeypatch):
    waits = []
    monkeypatch.setattr("omnisim.client.time.sleep", waits.append)
    return waits


def test_memory_busy_is_sent_again_after_its_retry_after(slept):
    stored = {"id": "01-log", "samples": 3}
    client, seen = scripted([busy("2"), busy("1.5"), httpx.Response(201, json=stored)])
    assert client.upload_experiment(b"t,i1\n0,1\n1,2\n2,3\n", name="log") == stored
    assert slept == [2.0, 1.5]
    # The same request, body and all (its multipart boundary aside), each time.
    def unbounded(request):
        method, path, body = request
        boundary = body.split(b"\r\n", 1)[0]
        return method, path, body.replace(boundary, b"--B")
    assert len(seen) == 3 and unbounded(seen[0]) == unbounded(seen[1]) == unbounded(seen[2])
    assert b"t,i1\n0,1\n1,2\n2,3\n" in seen[2][2]


def test_memory_busy_is_retried_a_bounded_number_of_times_then_raised(slept):
    client, seen = scripted([busy("60") for _ in range(10)], memory_retries=2, max_retry_wait=5)
    with pytest.raises(OmnisimError) as error:
        client.create_run("paperC-omni-square")
    e = error.value
    assert (e.status, e.code, e.retries, e.retry_after) == (503, "memory_busy", 2, 60.0)
    assert "still busy after 2 retries" in e.message and "--memory-budget-mb" in e.message
    assert len(seen) == 3
    # Retry-After is honoured up to the client's cap.
    assert slept == [5.0, 5.0]


def test_no_retries_when_told_so(slept):
    client, seen = scripted([busy()], memory_retries=0)
    with pytest.raises(OmnisimError) as error:
        client.create_run("paperC-omni-square")
    assert (error.value.code, error.value.retries, len(seen), slept) == ("memory_busy", 0, 1, [])


def test_another_503_is_not_retried(slept):
    down = httpx.Response(503, json={"error": {"code": "shutting_down", "message": "stopping"}})
    client, seen = scripted([down])
    with pytest.raises(OmnisimError) as error:
        client.create_run("paperC-omni-square")
    assert (error.value.code, len(seen), slept) == ("shutting_down", 1, [])


def test_a_body_too_slow_is_raised_at_once_and_says_why(slept):
    client, seen = scripted([httpx.Response(408, json=SLOW)])
    with pytest.raises(OmnisimError) as error:
        client.upload_experiment(b"t,i1\n0,1\n", name="log")
    e = error.value
    assert (e.status, e.code, len(seen), slept) == (408, "body_too_slow", 1, [])
    assert "--min-body-rate" in e.message and "nothing was stored" in e.message
    assert e.details["min_bytes_per_s"] == 1024


def test_a_degraded_health_is_returned_not_raised():
    body = {"status": "degraded", "version": "0.1.0", "db": "ok", "integrity": "damaged: page 3",
            "store": "sqlite", "queue": {}, "memory": {"limit_bytes": 100, "used_bytes": 40}}
    client, _ = scripted([httpx.Response(503, json=body), httpx.Response(503, json=body),
                          httpx.Response(503, json=body)])
    assert client.health() == body
    assert client.integrity() == "damaged: page 3"
    assert client.memory() == {"limit_bytes": 100, "used_bytes": 40, "free_bytes": 60}


def test_the_health_fields_on_the_server(omnisim_server):
    health = omnisim_server.health()
    assert health["integrity"] in ("checking", "ok", "not_checked"), health
    memory = omnisim_server.memory()
    assert memory["limit_bytes"] > 0 and memory["used_bytes"] >= 0
    assert memory["free_bytes"] == memory["limit_bytes"] - memory["used_bytes"]
    assert omnisim_server.integrity() in ("checking", "ok", "not_checked")
