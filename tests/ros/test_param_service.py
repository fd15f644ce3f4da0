"""policy_node.param_service on a small node (in-process node, the set services' child process):
the ctypes reading of rclpy's C request, all-or-nothing requests, refusal before conversion."""
from __future__ import annotations

import pytest
import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue, SetParametersResult
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from rclpy.node import Node
from rclpy.parameter import Parameter

from policy_node.param_service import ParameterServices, layout_problem

CAP = 1000


@pytest.fixture(scope="module")
def served():
    rclpy.init()
    node = Node("param_test_node", start_parameter_services=False)
    node.declare_parameter("w", Parameter.Type.BYTE_ARRAY)
    node.declare_parameter("x", 1)
    seen: list[list[tuple[str, object]]] = []
    checked: list[list[str]] = []

    def on_set(params):
        seen.append([(p.name, b"".join(p.value) if p.type_ == Parameter.Type.BYTE_ARRAY else p.value)
                     for p in params])
        if any(p.name == "x" and p.value < 0 for p in params):
            return SetParametersResult(successful=False, reason="x must be >= 0")
        return SetParametersResult(successful=True)

    def prevalidate(raw):
        checked.append([p.name for p in raw])
        return "w: bad magic" if any(p.name == "w" and p.value[:1] == b"\xff" for p in raw) else ""

    node.add_on_set_parameters_callback(on_set)
    services = ParameterServices(node, lambda name: (CAP, "w_cap"), prevalidate, byte_array_names=("w",))
    client = rclpy.create_node("param_test_client")
    yield {"node": node, "client": client, "seen": seen, "checked": checked, "services": services}
    services.close()
    client.destroy_node()
    node.destroy_node()
    rclpy.shutdown()


def call(ctx, srv_type, suffix: str, request):
    cl = ctx["client"].create_client(srv_type, f"/param_test_node/{suffix}")
    assert cl.wait_for_service(timeout_sec=30.0)
    future = cl.call_async(request)
    rclpy.spin_until_future_complete(ctx["client"], future, timeout_sec=30.0)
    ctx["client"].destroy_client(cl)
    assert future.done(), f"{suffix} did not answer"
    return future.result()


def byte_param(name: str, data: bytes) -> ParameterMsg:
    return ParameterMsg(name=name, value=ParameterValue(type=ParameterType.PARAMETER_BYTE_ARRAY,
                                                        byte_array_value=[bytes([b]) for b in data]))


def int_param(name: str, value: int) -> ParameterMsg:
    return ParameterMsg(name=name, value=ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value))


def test_the_ctypes_reader_reads_what_rclpy_writes() -> None:
    assert layout_problem() == ""


def test_the_set_services_run_in_a_child_process(served) -> None:
    assert served["services"].child is not None and served["services"].child.poll() is None


def test_a_valid_request_is_set_whole(served) -> None:
    resp = call(served, SetParameters, "set_parameters", SetParameters.Request(
        parameters=[byte_param("w", b"abc"), int_param("x", 5)]))
    assert [r.successful for r in resp.results] == [True, True]
    assert served["seen"][-1] == [("w", b"abc"), ("x", 5)]          # one callback for both
    got = call(served, GetParameters, "get_parameters", GetParameters.Request(names=["w", "x"]))
    assert b"".join(got.values[0].byte_array_value) == b"abc" and got.values[1].integer_value == 5


@pytest.mark.parametrize("service", ["set_parameters", "set_parameters_atomically"])
def test_one_bad_value_refuses_the_whole_request(served, service: str) -> None:
    srv_type = SetParameters if service == "set_parameters" else SetParametersAtomically
    resp = call(served, srv_type, service, srv_type.Request(parameters=[byte_param("w", b"xyz"), int_param("x", -1)]))
    results = resp.results if service == "set_parameters" else [resp.result]
    assert not any(r.successful for r in results) and all("x must be >= 0" in r.reason for r in results)
    got = call(served, GetParameters, "get_parameters", GetParameters.Request(names=["w", "x"]))
    assert b"".join(got.values[0].byte_array_value) == b"abc" and got.values[1].integer_value == 5


def test_prevalidate_sees_the_bytes_and_refuses_before_conversion(served) -> None:
    n = len(served["seen"])
    resp = call(served, SetParameters, "set_parameters", SetParameters.Request(parameters=[byte_param("w", b"\xff1")]))
    assert not resp.results[0].successful and resp.results[0].reason == "w: bad magic"
    assert len(served["seen"]) == n            # the node's callback never ran


def test_an_oversized_byte_array_is_refused_by_the_child(served) -> None:
    checks = len(served["checked"])
    resp = call(served, SetParametersAtomically, "set_parameters_atomically",
                SetParametersAtomically.Request(parameters=[byte_param("w", bytes(CAP + 1))]))
    assert not resp.result.successful
    assert resp.result.reason == f"w: {CAP + 1} bytes exceed the cap of {CAP} bytes (w_cap); refused before conversion"
    assert len(served["checked"]) == checks    # never forwarded to the node


def test_an_undeclared_parameter_is_refused_with_its_name(served) -> None:
    resp = call(served, SetParameters, "set_parameters", SetParameters.Request(parameters=[int_param("nope", 1)]))
    assert not resp.results[0].successful and "nope" in resp.results[0].reason


def test_the_in_process_fallback_serves_the_same_semantics(served) -> None:
    """Without the child (in_process=True) the set services run in the helper thread, with
    the same refusal before conversion and the same all-or-nothing result."""
    node = Node("param_fallback_node", start_parameter_services=False)
    node.declare_parameter("w", Parameter.Type.BYTE_ARRAY)
    node.declare_parameter("x", 1)
    node.add_on_set_parameters_callback(
        lambda ps: SetParametersResult(successful=all(p.name != "x" or p.value >= 0 for p in ps), reason="x < 0"))
    services = ParameterServices(node, lambda name: (CAP, "w_cap"), in_process=True)
    try:
        assert services.child is None

        def set_(params):
            cl = served["client"].create_client(SetParameters, "/param_fallback_node/set_parameters")
            assert cl.wait_for_service(timeout_sec=30.0)
            fut = cl.call_async(SetParameters.Request(parameters=params))
            rclpy.spin_until_future_complete(served["client"], fut, timeout_sec=30.0)
            served["client"].destroy_client(cl)
            return [(r.successful, r.reason) for r in fut.result().results]

        assert set_([byte_param("w", b"ok"), int_param("x", 2)]) == [(True, ""), (True, "")]
        refused = set_([byte_param("w", b"no"), int_param("x", -2)])
        assert [ok for ok, _r in refused] == [False, False] and node.get_parameter("x").value == 2
        big = set_([byte_param("w", bytes(CAP + 5))])
        assert big == [(False, f"w: {CAP + 5} bytes exceed the cap of {CAP} bytes (w_cap); refused before conversion")]
    finally:
        services.close()
        node.destroy_node()
