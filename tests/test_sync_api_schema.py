"""Property-based run of the OpenAPI document (firmware/docs/sync-api.yaml) against the real
poolcap-syncd: every generated request, valid or not, must get a documented status, content type,
headers and body — and never a server error."""

from __future__ import annotations

from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings

from poolcap.sync.testing import Syncd, write_session

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "firmware" / "docs" / "sync-api.yaml"


@pytest.fixture(scope="module")
def live_device(tmp_path_factory, build_dir):
    base = tmp_path_factory.mktemp("schema-device")
    d = Syncd(build_dir / "syncd" / "poolcap-syncd", base / "sessions", base)
    d.store.mkdir(parents=True)
    for i in range(2):
        write_session(d.store, f"20261212T10{i}000Z-abcde{i}", frames=50, raw_bytes=300_000, seed=i)
    with d:
        yield d


@pytest.fixture(scope="module")
def api_schema(live_device):
    return schemathesis.from_path(str(DOC), base_url=live_device.url)


@pytest.fixture(scope="module")
def api_schema_negative(live_device):
    # Deliberately invalid requests: bad names, bodies, ranges. Only for operations that take
    # parameters; elsewhere the only thing to spoil is the token, which we set ourselves (and
    # test_sync_security.py covers).
    return schemathesis.from_path(str(DOC), base_url=live_device.url,
                                  data_generation_methods=[schemathesis.DataGenerationMethod.negative])


schema = schemathesis.from_pytest_fixture("api_schema")
negative = schemathesis.from_pytest_fixture("api_schema_negative").include(path_regex=r"\{name\}")
EXAMPLES = settings(max_examples=12, deadline=None, suppress_health_check=list(HealthCheck))


def _call(case, device):
    case.call_and_validate(headers={"Authorization": f"Bearer {device.token}"},
                           checks=schemathesis.checks.ALL_CHECKS)


@schema.parametrize()
@EXAMPLES
def test_every_operation_conforms(case, live_device):
    _call(case, live_device)


@negative.parametrize()
@EXAMPLES
def test_invalid_requests_are_rejected_as_documented(case, live_device):
    # cpp-httplib answers a malformed Range 416 before any route runs (after the token check,
    # see firmware/syncd/README.md), so it would hide the 400 for a bad name that this run is
    # about; Range is covered by the positive run and by test_sync_security.py.
    if case.headers:
        case.headers.pop("Range", None)
    _call(case, live_device)


def test_document_is_valid_openapi_and_lists_every_route_the_device_serves():
    schema = schemathesis.from_path(str(DOC), validate_schema=True)  # against the OpenAPI 3.0 meta-schema
    assert len(list(schema.get_all_operations())) == 6
    doc = DOC.read_text()
    for route in ("/v1/status", "/v1/sessions", "/v1/sessions/{name}", "/v1/sessions/{name}/manifest",
                  "/v1/sessions/{name}/files/{path}", "/v1/sessions/{name}/ack"):
        assert f"  {route}:" in doc, route
