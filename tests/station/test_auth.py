import pytest

from uavpatrol.errors import UserError
from uavpatrol.station.auth import AccessPolicy, bearer_token, check_bind, is_loopback_host

TOKEN = "s3cret-token-123"


@pytest.mark.parametrize("host", ["127.0.0.1", "127.8.9.1", "localhost", "::1", "[::1]"])
def test_loopback_needs_no_token(host):
    assert is_loopback_host(host)
    check_bind(host, None)


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.20", "::", "station.local"])
def test_other_addresses_refuse_to_start_without_a_token(host):
    assert not is_loopback_host(host)
    with pytest.raises(UserError, match="refusing to bind the ground station to .* without a token"):
        check_bind(host, None)
    check_bind(host, TOKEN)


@pytest.mark.parametrize("token", ["short", "x" * 257, "has space in it!!", "tab\there-token"])
def test_weak_or_odd_tokens_are_refused(token):
    with pytest.raises(UserError, match="token"):
        check_bind("0.0.0.0", token)


def test_control_verdicts():
    open_policy = AccessPolicy("127.0.0.1", 8765)
    assert open_policy.control_verdict(None) == 0
    locked = AccessPolicy("0.0.0.0", 8765, TOKEN)
    assert locked.control_verdict(None) == 401
    assert locked.control_verdict("") == 401
    assert locked.control_verdict("wrong-token-123") == 403
    assert locked.control_verdict(TOKEN) == 0
    assert locked.control_verdict("ünïcode-token") == 403


def test_origin_check():
    policy = AccessPolicy("127.0.0.1", 8765)
    assert policy.origin_allowed(None, "127.0.0.1:8765")
    assert policy.origin_allowed("http://127.0.0.1:8765", "127.0.0.1:8765")
    assert not policy.origin_allowed("http://evil.example", "127.0.0.1:8765")
    assert not policy.origin_allowed("http://127.0.0.1:9999", "127.0.0.1:8765")
    assert not policy.origin_allowed("null", "127.0.0.1:8765")
    assert not policy.origin_allowed("file://", "127.0.0.1:8765")


def test_bearer_token():
    assert bearer_token("Bearer abc") == "abc"
    assert bearer_token("bearer  abc ") == "abc"
    assert bearer_token("Basic abc") is None
    assert bearer_token(None) is None
    assert bearer_token("Bearer ") is None
