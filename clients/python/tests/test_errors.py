"""Errors raise OmnisimError with the status, code and details.path of the answer."""

import pytest

from omnisim import Client, OmnisimError


def test_an_invalid_field_names_its_path(omnisim_server):
    with pytest.raises(OmnisimError) as error:
        omnisim_server.create_run("paperC-omni-square", supply_v=-3)
    e = error.value
    assert (e.status, e.code, e.path) == (422, "invalid_field", "supply_v")
    assert "> 0" in e.message and e.details["errors"][0]["path"] == "supply_v"
    assert str(e).startswith("422 invalid_field at supply_v: ")


def test_unknown_scenario_bad_query_and_unknown_id(omnisim_server):
    client = omnisim_server
    with pytest.raises(OmnisimError) as unknown:
        client.create_run("no-such-scenario")
    assert (unknown.value.status, unknown.value.code, unknown.value.path) == (404, "unknown_scenario", "scenario")
    assert "paperC-omni-square" in unknown.value.details["known"]
    with pytest.raises(OmnisimError) as bad:
        client.list_runs(limit=-1)
    assert (bad.value.status, bad.value.code, bad.value.path) == (400, "bad_query", "limit")
    with pytest.raises(OmnisimError) as missing:
        client.get_experiment("nope")
    assert (missing.value.status, missing.value.code, missing.value.path) == (404, "not_found", None)


def test_no_server_is_a_connection_error():
    with Client("http://127.0.0.1:9", timeout=2) as client:
        with pytest.raises(OmnisimError) as error:
            client.health()
    assert error.value.status is None and error.value.code == "connection_error"


def test_a_token_is_sent_as_a_bearer():
    from omnisim.testing import start_server

    secret = "lab-secret-0123456789"
    with start_server(env={"OMNISIM_TOKENS": f"lab:write:{secret},viewer:read:viewer-0123456789abc"}) as anonymous:
        with pytest.raises(OmnisimError) as refused:
            anonymous.scenarios()
        assert refused.value.status == 401
        with Client(anonymous.url, token=secret) as client:
            assert client.wait(client.create_run("paperC-omni-square", sample_hz=50))["status"] == "done"
        with Client(anonymous.url, token="viewer-0123456789abc") as viewer:
            assert viewer.scenarios()
            with pytest.raises(OmnisimError) as read_only:
                viewer.create_run("paperC-omni-square")
            assert (read_only.value.status, read_only.value.code) == (403, "read_only_token")
