"""Parameter services of a node that never hold up its control loop, all or nothing per request.

Why (measured on this project's machines): rclpy's parameter services convert a request to
Python before anything can look at it. A byte-array value becomes a list of one-byte ``bytes``
objects, built in C with the GIL held (~0.15 s per 10 MB), then type-checked element by element
in Python (~0.6 s per 10 MB); a 50 MB weight push froze the policy node's controller for 23-36 s
before its size was even checked. And rclpy's ``set_parameters`` applies each parameter on its
own, so a request holding a valid actor and bad reward weights swapped the actor while
reporting failure.

Even taking a large request costs: rmw deserializes all of it into the C message while rclpy
holds the GIL (measured: 0.63 s for 100 MB at load 12, which stopped every other thread of the
process). What :class:`ParameterServices` does instead:

* ``set_parameters`` and ``set_parameters_atomically`` are served by a small child process
  (``python -m policy_node.param_service``, a hidden node ``_<name>_set_parameters`` in the
  same namespace, serving ``<name>/set_parameters`` ... as rclpy names them). Large requests
  are received and taken there, in another process with its own GIL; the child dies with its
  parent (PR_SET_PDEATHSIG). It takes requests through a converter that reads rclpy's C message
  with ctypes (:func:`read_request`): a byte array is measured first and copied with one memcpy
  only when within its cap; an oversized one is refused there, never reaching the node. The
  rest is forwarded over a socket pair (a JSON header and the raw bytes) to a thread of the
  node, which applies it and sends back the result. The C layout reading is checked against
  rclpy's own conversion at start; if they disagree (another rcl_interfaces layout) or the
  child cannot start, the set services are served in-process instead (rclpy's conversion) and
  the node says so.
* The four read services (get, list, describe, get types) are rclpy's own, hosted by a hidden
  helper node (``_<name>_parameters``) spun by its own executor in a background thread. The
  node itself is created with ``start_parameter_services=False``; its control callbacks run in
  the main thread and never wait behind a request.
* Every request is all or nothing through both services: ``prevalidate`` sees the whole request
  first (the policy node parses weights there), then all parameters are set in one
  ``set_parameters_atomically`` call, or none is and every result carries the reason.
"""
from __future__ import annotations

import ctypes
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
from dataclasses import dataclass
from typing import Any, Callable

from rcl_interfaces.msg import ParameterType, ParameterValue, SetParametersResult
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_service import ParameterService
from rclpy.qos import qos_profile_parameters
from rclpy.signals import SignalHandlerOptions

# rclpy's parameter that starts a node's ~/get_type_description service; the helper nodes here
# (and the policy node) turn it off: it costs ~14 MB per process (bench/bench_policy_node.py).
TYPE_DESCRIPTION_PARAM = "start_type_description_service"

MAX_ARRAY_ITEMS = 100_000        # non-byte arrays longer than this are refused unconverted
DEFAULT_BYTE_CAP = 1024 * 1024   # byte arrays of parameters without a cap of their own
_CHUNK = 1 << 20                 # bytes turned into rclpy's list form per C call (GIL release points)


# --------------------------------------------------------------------------- the C message

class _Seq(ctypes.Structure):
    """rosidl_runtime_c sequences and strings: data pointer, size, capacity."""
    _fields_ = [("data", ctypes.c_void_p), ("size", ctypes.c_size_t), ("capacity", ctypes.c_size_t)]


class _CValue(ctypes.Structure):
    """rcl_interfaces__msg__ParameterValue (field order of ParameterValue.msg)."""
    _fields_ = [("type", ctypes.c_uint8), ("bool_value", ctypes.c_bool),
                ("integer_value", ctypes.c_int64), ("double_value", ctypes.c_double),
                ("string_value", _Seq), ("byte_array_value", _Seq), ("bool_array_value", _Seq),
                ("integer_array_value", _Seq), ("double_array_value", _Seq),
                ("string_array_value", _Seq)]


class _CParameter(ctypes.Structure):
    """rcl_interfaces__msg__Parameter; a SetParameters(Atomically) request is one sequence of them."""
    _fields_ = [("name", _Seq), ("value", _CValue)]


@dataclass(frozen=True)
class Oversized:
    """A value that was not converted because it exceeds its cap."""

    size: int            # bytes (byte arrays) or items (other arrays)
    cap: int
    cap_name: str        # the parameter that sets the cap, or "" for the fixed item cap

    def reason(self, name: str) -> str:
        if self.cap_name:
            return (f"{name}: {self.size} bytes exceed the cap of {self.cap} bytes ({self.cap_name}); "
                    "refused before conversion")
        return f"{name}: {self.size} items exceed the cap of {self.cap} items; refused before conversion"


@dataclass
class RawParameter:
    """One parameter of a request: name, rcl_interfaces ParameterType code, Python value
    (``bytes`` for a byte array, :class:`Oversized` when refused unconverted)."""

    name: str
    type_: int
    value: Any


@dataclass
class RawRequest:
    parameters: list[RawParameter]
    error: str = ""      # set if the converter failed (the request is refused)


def _text(seq: _Seq) -> str:
    return ctypes.string_at(seq.data, seq.size).decode("utf-8", "replace") if seq.size else ""


def _array(seq: _Seq, ctype: Any) -> list:
    return list((ctype * seq.size).from_address(seq.data)) if seq.size else []


def read_request(address: int, byte_cap: Callable[[str], tuple[int, str]],
                 max_items: int = MAX_ARRAY_ITEMS) -> RawRequest:
    """The SetParameters(Atomically) request at `address` (rclpy's C message) as a RawRequest.

    `byte_cap(name)` gives (cap in bytes, name of the parameter setting it) for a byte array."""
    req = _Seq.from_address(address)
    out: list[RawParameter] = []
    for p in ((_CParameter * req.size).from_address(req.data) if req.size else []):
        name, v = _text(p.name), p.value
        t = int(v.type)
        value: Any = None
        if t == ParameterType.PARAMETER_BOOL:
            value = bool(v.bool_value)
        elif t == ParameterType.PARAMETER_INTEGER:
            value = int(v.integer_value)
        elif t == ParameterType.PARAMETER_DOUBLE:
            value = float(v.double_value)
        elif t == ParameterType.PARAMETER_STRING:
            value = _text(v.string_value)
        elif t == ParameterType.PARAMETER_BYTE_ARRAY:
            cap, cap_name = byte_cap(name)
            n = v.byte_array_value.size
            value = Oversized(n, cap, cap_name) if n > cap else (
                ctypes.string_at(v.byte_array_value.data, n) if n else b"")
        elif t in (ParameterType.PARAMETER_BOOL_ARRAY, ParameterType.PARAMETER_INTEGER_ARRAY,
                   ParameterType.PARAMETER_DOUBLE_ARRAY, ParameterType.PARAMETER_STRING_ARRAY):
            seq, ctype = {ParameterType.PARAMETER_BOOL_ARRAY: (v.bool_array_value, ctypes.c_bool),
                          ParameterType.PARAMETER_INTEGER_ARRAY: (v.integer_array_value, ctypes.c_int64),
                          ParameterType.PARAMETER_DOUBLE_ARRAY: (v.double_array_value, ctypes.c_double),
                          ParameterType.PARAMETER_STRING_ARRAY: (v.string_array_value, _Seq)}[t]
            if seq.size > max_items:
                value = Oversized(int(seq.size), max_items, "")
            else:
                value = _array(seq, ctype)
                if t == ParameterType.PARAMETER_STRING_ARRAY:
                    value = [_text(s) for s in value]
                elif t == ParameterType.PARAMETER_BOOL_ARRAY:
                    value = [bool(b) for b in value]
        out.append(RawParameter(name, t, value))
    return RawRequest(out)


def raw_from_message(msg: ParameterMsg) -> RawParameter:
    """A RawParameter of an rclpy Parameter message (the fallback path)."""
    p = Parameter.from_parameter_msg(msg)
    value = b"".join(p.value) if p.type_ == Parameter.Type.BYTE_ARRAY else p.value
    return RawParameter(p.name, int(p.type_), value)


def byte_list(data: bytes) -> list[bytes]:
    """rclpy's form of a byte-array value (a list of 1-byte ``bytes``), built in 1 MB chunks so
    that the GIL is released between them."""
    out: list[bytes] = []
    view = memoryview(data).cast("c")
    for i in range(0, len(data), _CHUNK):
        out.extend(view[i:i + _CHUNK])
    return out


def to_parameter(raw: RawParameter) -> Parameter:
    """The rclpy Parameter of a (not oversized) RawParameter."""
    ptype = Parameter.Type(raw.type_)
    value = byte_list(raw.value) if ptype == Parameter.Type.BYTE_ARRAY else raw.value
    return Parameter(raw.name, ptype, None if ptype == Parameter.Type.NOT_SET else value)


# --------------------------------------------------------------------------- request types

_PyCapsule_New = ctypes.pythonapi.PyCapsule_New
_PyCapsule_New.restype = ctypes.py_object
_PyCapsule_New.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p]
_PyCapsule_GetPointer = ctypes.pythonapi.PyCapsule_GetPointer
_PyCapsule_GetPointer.restype = ctypes.c_void_p
_PyCapsule_GetPointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
_CONVERT_TO_PY = ctypes.PYFUNCTYPE(ctypes.py_object, ctypes.c_void_p)


def _capsule_function(capsule: Any, prototype: Any) -> Any:
    return prototype(_PyCapsule_GetPointer(capsule, None))


class _FastType:
    """A service type whose Request class makes rclpy call :func:`read_request` on the C message
    instead of building the Python message (rclpy looks up ``_CONVERT_TO_PY`` and the create /
    destroy functions on the request class's metaclass)."""

    def __init__(self, srv_type: Any, byte_cap: Callable[[str], tuple[int, str]]) -> None:
        real = srv_type.Request.__class__
        real.__import_type_support__()

        def convert(address: int) -> Any:
            try:
                return read_request(address, byte_cap)
            except BaseException as exc:           # never let an exception cross into C
                return RawRequest([], error=f"could not read the request: {exc!r}")

        self._callback = _CONVERT_TO_PY(convert)    # kept alive as long as the type is
        capsule = _PyCapsule_New(ctypes.cast(self._callback, ctypes.c_void_p), None, None)
        meta = type("FastRequestMeta", (type,), {
            "_CREATE_ROS_MESSAGE": real._CREATE_ROS_MESSAGE, "_DESTROY_ROS_MESSAGE": real._DESTROY_ROS_MESSAGE,
            "_CONVERT_FROM_PY": real._CONVERT_FROM_PY, "_TYPE_SUPPORT": real._TYPE_SUPPORT,
            "_CONVERT_TO_PY": capsule})
        self.Request = meta("FastRequest", (), {})
        self.Response = srv_type.Response


def layout_problem() -> str:
    """'' if :func:`read_request` reads what rclpy's own conversion writes, else what differs."""
    real = SetParameters.Request.__class__
    real.__import_type_support__()
    T = ParameterType
    values = [("b", T.PARAMETER_BYTE_ARRAY, "byte_array_value", [b"\x01", b"\xfe", b"\x00"], b"\x01\xfe\x00"),
              ("f", T.PARAMETER_BOOL, "bool_value", True, True),
              ("i", T.PARAMETER_INTEGER, "integer_value", -7, -7),
              ("d", T.PARAMETER_DOUBLE, "double_value", 2.5, 2.5),
              ("s", T.PARAMETER_STRING, "string_value", "abc", "abc"),
              ("fa", T.PARAMETER_BOOL_ARRAY, "bool_array_value", [True, False], [True, False]),
              ("ia", T.PARAMETER_INTEGER_ARRAY, "integer_array_value", [1, -2, 3], [1, -2, 3]),
              ("da", T.PARAMETER_DOUBLE_ARRAY, "double_array_value", [0.5, -1.0], [0.5, -1.0]),
              ("sa", T.PARAMETER_STRING_ARRAY, "string_array_value", ["x", "yz"], ["x", "yz"])]
    sample = SetParameters.Request(parameters=[
        ParameterMsg(name=n, value=ParameterValue(type=t, **{field: v})) for n, t, field, v, _ in values])
    create = _capsule_function(real._CREATE_ROS_MESSAGE, ctypes.PYFUNCTYPE(ctypes.c_void_p))
    destroy = _capsule_function(real._DESTROY_ROS_MESSAGE, ctypes.PYFUNCTYPE(None, ctypes.c_void_p))
    from_py = _capsule_function(real._CONVERT_FROM_PY,
                                ctypes.PYFUNCTYPE(ctypes.c_bool, ctypes.py_object, ctypes.c_void_p))
    address = create()
    if not address:
        return "could not create a C request"
    try:
        if not from_py(sample, address):
            return "rclpy could not convert the sample request"
        got = read_request(address, lambda _name: (1 << 30, ""))
    finally:
        destroy(address)
    want = [RawParameter(n, t, expected) for n, t, _f, _v, expected in values]
    return "" if got.parameters == want else f"read {got.parameters}, expected {want}"


# --------------------------------------------------------------------------- the services

class _Facade:
    """Looks like `node` to rclpy's ParameterService but creates the services on `host`."""

    def __init__(self, node: Node, host: Node) -> None:
        self._node = node
        self._host = host

    def get_name(self) -> str:
        return self._node.get_name()

    def create_service(self, *args: Any, **kwargs: Any) -> Any:
        return self._host.create_service(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._node, name)


class ParameterServices:
    """The parameter services of `node` (created with ``start_parameter_services=False``),
    served from a background thread.

    byte_cap(name) -> (cap in bytes, name of the parameter that sets it), for byte arrays.
    prevalidate(raw parameters) -> '' or the reason to refuse the whole request; it runs before
    any value is converted to rclpy's form (the policy node parses weights there).
    done(raw parameters) runs after every request, accepted or not (the node frees memory).
    """

    def __init__(self, node: Node, byte_cap: Callable[[str], tuple[int, str]],
                 prevalidate: Callable[[list[RawParameter]], str] = lambda raw: "",
                 done: Callable[[list[RawParameter]], None] = lambda raw: None,
                 byte_array_names: tuple[str, ...] = (), in_process: bool = False) -> None:
        self.node = node
        self.prevalidate = prevalidate
        self.done = done
        self.host = Node(f"_{node.get_name()}_parameters", namespace=node.get_namespace(),
                         context=node.context, use_global_arguments=False,
                         start_parameter_services=False, enable_rosout=False,
                         parameter_overrides=[Parameter(TYPE_DESCRIPTION_PARAM, value=False)])
        self._facade = _Facade(node, self.host)
        ParameterService(self._facade)         # the four read services, with rclpy's semantics
        base = node.get_name()
        for srv in list(self.host.services):   # the set services are served below
            if srv.srv_name in (f"{base}/set_parameters", f"{base}/set_parameters_atomically"):
                self.host.destroy_service(srv)
        self._stop = threading.Event()
        self.child: subprocess.Popen | None = None
        problem = layout_problem()
        if problem:
            node.get_logger().warning(f"parameter requests are converted by rclpy (slow for large byte "
                                      f"arrays): the C layout check failed: {problem}")
        elif not in_process:
            caps = {n: byte_cap(n) for n in byte_array_names}
            try:
                self._start_child(caps)
            except OSError as exc:
                node.get_logger().warning(f"could not start the parameter set process ({exc}); serving "
                                          "set_parameters in-process")
        if self.child is None:
            for srv_type, suffix, handler in ((SetParameters, "set_parameters", self._on_set),
                                              (SetParametersAtomically, "set_parameters_atomically",
                                               self._on_set_atomically)):
                srv = self.host.create_service(srv_type, f"{base}/{suffix}", handler,
                                               qos_profile=qos_profile_parameters)
                if not problem:
                    srv.srv_type = _FastType(srv_type, byte_cap)
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(self.host)
        self._thread = threading.Thread(target=self._spin, name="parameter-services", daemon=True)
        self._thread.start()

    def _start_child(self, caps: dict[str, tuple[int, str]]) -> None:
        ours, theirs = socket.socketpair()
        self._sock = ours
        self.child = subprocess.Popen(
            [sys.executable, "-m", "policy_node.param_service", self.node.get_name(), self.node.get_namespace(),
             str(theirs.fileno()), json.dumps(caps)], pass_fds=(theirs.fileno(),), close_fds=True,
            # its own session: a terminal's Ctrl-C (sent to the whole foreground group) is the
            # node's to handle, and must not kill the child while it imports (a traceback, then
            # an error line from the node); the child ends with the node (close(), or its parent
            # pid turning 1) all the same
            start_new_session=True)
        theirs.close()
        self._forwarder = threading.Thread(target=self._serve_child, name="parameter-set-requests", daemon=True)
        self._forwarder.start()

    def _serve_child(self) -> None:
        """Apply the requests the child forwards, one at a time, and send back each result."""
        try:
            while not self._stop.is_set():
                msg = _receive(self._sock)
                if msg is None:
                    break
                header, blobs = msg
                raw = _decode_params(header["parameters"], blobs)
                result = self.apply(raw, header.get("error", ""))
                _send(self._sock, {"successful": bool(result.successful), "reason": result.reason})
        except OSError:
            pass
        if not self._stop.is_set():
            code = self.child.poll() if self.child is not None else None
            self.node.get_logger().error(f"the parameter set process ended (exit code {code}): "
                                         "set_parameters is no longer served")

    def _spin(self) -> None:
        while not self._stop.is_set() and self.node.context.ok():
            try:
                self._executor.spin_once(timeout_sec=0.1)
            except Exception as exc:               # keep serving; say what went wrong
                if self._stop.is_set() or not self.node.context.ok():
                    return
                self.node.get_logger().error(f"parameter service failed: {exc!r}")

    def close(self) -> None:
        self._stop.set()
        if self.child is not None:
            self.child.terminate()
            try:
                self.child.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                self.child.kill()
            self._sock.close()
        self._thread.join(timeout=2.0)
        self._executor.shutdown(timeout_sec=1.0)
        self.host.destroy_node()

    # -- requests --------------------------------------------------------------------------
    @staticmethod
    def _raw(request: Any) -> tuple[list[RawParameter], str]:
        if isinstance(request, RawRequest):
            return request.parameters, request.error
        return [raw_from_message(m) for m in request.parameters], ""

    def apply(self, raw: list[RawParameter], error: str = "") -> SetParametersResult:
        """Set every parameter of one request, or none; the result says why not."""
        try:
            if error:
                return SetParametersResult(successful=False, reason=error)
            if not raw:
                return SetParametersResult(successful=False, reason="the request holds no parameter")
            for p in raw:
                if isinstance(p.value, Oversized):
                    reason = p.value.reason(p.name)
                    self.node.get_logger().warning(f"rejected parameter change: {reason}")
                    return SetParametersResult(successful=False, reason=reason)
            reason = self.prevalidate(raw)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
            undeclared = [p.name for p in raw if not self.node.has_parameter(p.name)]
            if undeclared:
                return SetParametersResult(successful=False, reason=f"undeclared parameter(s) {undeclared}")
            try:
                params = [to_parameter(p) for p in raw]
                return self.node.set_parameters_atomically(params)
            except (ParameterNotDeclaredException, TypeError, ValueError) as exc:
                return SetParametersResult(successful=False, reason=f"{type(exc).__name__}: {exc}")
        finally:
            self.done(raw)

    def _on_set(self, request: Any, response: SetParameters.Response) -> SetParameters.Response:
        raw, error = self._raw(request)
        result = self.apply(raw, error)
        if not result.successful and len(raw) > 1:
            result.reason = f"nothing of this request was set: {result.reason}"
        response.results = [SetParametersResult(successful=result.successful, reason=result.reason)
                            for _ in (raw or [None])]
        return response

    def _on_set_atomically(self, request: Any,
                           response: SetParametersAtomically.Response) -> SetParametersAtomically.Response:
        raw, error = self._raw(request)
        response.result = self.apply(raw, error)
        return response



# --------------------------------------------------------------------------- the child process

def limit_malloc_arenas(arenas: int = 2) -> None:
    """Cap glibc's malloc arenas (mallopt M_ARENA_MAX) before the DDS threads start: each
    thread that allocates otherwise gets its own arena, and a node has about 20 threads."""
    try:
        ctypes.CDLL("libc.so.6").mallopt(-8, int(arenas))     # M_ARENA_MAX
    except (OSError, AttributeError):
        pass


def trim_heap() -> None:
    """Return freed heap memory to the system (glibc malloc_trim)."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


def _send(sock: socket.socket, header: dict, blobs: list[bytes] = ()) -> None:
    head = json.dumps(header).encode()
    sock.sendall(struct.pack("<Q", len(head)) + head)
    for blob in blobs:
        sock.sendall(blob)


def _recv_exact(sock: socket.socket, n: int) -> bytes | None:
    buf = bytearray(n)
    view, got = memoryview(buf), 0
    while got < n:
        k = sock.recv_into(view[got:], n - got)
        if k == 0:
            return None
        got += k
    return bytes(buf)


def _receive(sock: socket.socket) -> tuple[dict, list[bytes]] | None:
    """One message (JSON header, then the byte arrays it announces); None at end of stream."""
    size = _recv_exact(sock, 8)
    if size is None:
        return None
    head = _recv_exact(sock, struct.unpack("<Q", size)[0])
    if head is None:
        return None
    header = json.loads(head)
    blobs = []
    for n in header.get("blobs", []):
        blob = _recv_exact(sock, n) if n else b""
        if blob is None:
            return None
        blobs.append(blob)
    return header, blobs


def _encode_params(raw: list[RawParameter]) -> tuple[list[dict], list[bytes]]:
    items, blobs = [], []
    for p in raw:
        if isinstance(p.value, Oversized):
            items.append({"name": p.name, "type": p.type_,
                          "oversized": [p.value.size, p.value.cap, p.value.cap_name]})
        elif isinstance(p.value, bytes):
            items.append({"name": p.name, "type": p.type_, "blob": len(blobs)})
            blobs.append(p.value)
        else:
            items.append({"name": p.name, "type": p.type_, "value": p.value})
    return items, blobs


def _decode_params(items: list[dict], blobs: list[bytes]) -> list[RawParameter]:
    out = []
    for it in items:
        if "oversized" in it:
            value: Any = Oversized(*it["oversized"])
        elif "blob" in it:
            value = blobs[it["blob"]]
        else:
            value = it.get("value")
        out.append(RawParameter(it["name"], int(it["type"]), value))
    return out


def _child_main(name: str, namespace: str, fd: int, caps_json: str) -> int:
    """Serve <name>/set_parameters(_atomically): take requests, refuse oversized byte arrays,
    forward the rest to the node over the socket `fd` and answer with its result."""
    import rclpy
    try:
        ctypes.CDLL("libc.so.6").prctl(1, signal.SIGKILL)    # PR_SET_PDEATHSIG: die with the node
    except (OSError, AttributeError):
        pass
    if os.getppid() == 1:
        return 0
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # a terminal's Ctrl-C is the node's to handle
    caps = {k: (int(v[0]), str(v[1])) for k, v in json.loads(caps_json).items()}

    def byte_cap(param: str) -> tuple[int, str]:
        return caps.get(param, (64 * 1024, "the cap of byte arrays this node does not declare"))

    sock = socket.socket(fileno=fd)
    limit_malloc_arenas()
    # No rclpy signal handlers either: they would shut this process's context down on the
    # terminal's Ctrl-C (an ExternalShutdownException traceback) while the node decides.
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f"_{name}_set_parameters", namespace=namespace, use_global_arguments=False,
                             start_parameter_services=False, enable_rosout=False,
                             parameter_overrides=[Parameter(TYPE_DESCRIPTION_PARAM, value=False)])
    lock = threading.Lock()

    def forward(request: Any) -> SetParametersResult:
        raw, error = ParameterServices._raw(request)
        for p in raw:                       # refused here: never sent to the node
            if isinstance(p.value, Oversized) and not error:
                error = p.value.reason(p.name)
        if error:
            items, blobs = [], []
        else:
            items, blobs = _encode_params(raw)
        with lock:
            _send(sock, {"parameters": items, "error": error, "blobs": [len(b) for b in blobs]}, blobs)
            reply = _receive(sock)
        del raw, items, blobs
        trim_heap()                        # a large request's buffers go back to the system
        if reply is None:
            raise SystemExit(0)
        return SetParametersResult(successful=reply[0]["successful"], reason=reply[0]["reason"])

    def on_set(request: Any, response: SetParameters.Response) -> SetParameters.Response:
        result = forward(request)
        n = len(request.parameters)
        if not result.successful and n > 1:
            result.reason = f"nothing of this request was set: {result.reason}"
        response.results = [SetParametersResult(successful=result.successful, reason=result.reason)
                            for _ in range(max(1, n))]
        return response

    def on_set_atomically(request: Any, response: SetParametersAtomically.Response) -> Any:
        response.result = forward(request)
        return response

    for srv_type, suffix, handler in ((SetParameters, "set_parameters", on_set),
                                      (SetParametersAtomically, "set_parameters_atomically", on_set_atomically)):
        srv = node.create_service(srv_type, f"{name}/{suffix}", handler, qos_profile=qos_profile_parameters)
        srv.srv_type = _FastType(srv_type, byte_cap)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_a: stop.set())
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set() and os.getppid() != 1:
            executor.spin_once(timeout_sec=0.2)
    except (SystemExit, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 5:
        print("usage: python -m policy_node.param_service <node name> <namespace> <socket fd> <caps JSON>",
              file=sys.stderr)
        sys.exit(2)
    sys.exit(_child_main(sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]))
