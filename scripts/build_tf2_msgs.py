#!/usr/bin/env python3
"""Build and install the ROS 2 message package ``tf2_msgs`` (``msg/TFMessage`` only) into a venv.

Why: the pip-installed ROS 2 Jazzy has no wheel of tf2_msgs, so rclpy cannot create a
publisher of ``tf2_msgs/msg/TFMessage`` and the simulator could not publish ``/tf`` and
``/tf_static`` as the real e-puck driver does. The wheels do ship the rosidl code generators
(Python packages, templates under ``share/``) and the C/C++ headers and libraries of every
dependency, so this script does what ament_cmake's ``rosidl_generate_interfaces`` does for
one message, without CMake:

1. write ``msg/TFMessage.msg`` (its one field, ``geometry_msgs/TransformStamped[] transforms``,
   is the public interface definition) and run the generators (C structs, Python module,
   typesupports c, fastrtps_c and introspection_c) through their Python APIs;
2. compile them with gcc/g++ into the libraries the runtime looks up by name
   (``lib/libtf2_msgs__rosidl_*.so``; the wheels' bootstrapper puts ``<venv>/lib`` on
   LD_LIBRARY_PATH) and the Python extension ``tf2_msgs_s__rosidl_typesupport_c.so``;
3. install them, the package ``tf2_msgs``, the interface files under ``share/tf2_msgs`` and
   the ament index markers, then check in a fresh interpreter that a TFMessage serializes.

Idempotent: a stamp (hash of this file) skips a rebuild; ``--force`` rebuilds. It never
overwrites a tf2_msgs it did not install (e.g. a future wheel). Takes about 2 s.
Exit codes: 0 built or up to date, 1 failed (the message names the step, command and output).
"""
from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig
import tempfile

PACKAGE = "tf2_msgs"
MSG_NAME = "TFMessage"
MSG_DEFINITION = "# A list of transforms, as tf2's /tf and /tf_static carry them.\n" \
                 "geometry_msgs/TransformStamped[] transforms\n"
DEPENDENCIES = ("geometry_msgs", "std_msgs", "builtin_interfaces")
STAMP_NAME = ".swarm_irl_build_stamp"          # in share/tf2_msgs: hash of the script that built it
OWNER_MARK = "_built_by_build_tf2_msgs"        # in the Python package: this script installed it


class BuildError(RuntimeError):
    """A step of the build failed; the message says which and why."""


def _run(cmd: list[str], what: str, env: dict[str, str] | None = None) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        raise BuildError(f"{what} failed (exit {proc.returncode}):\n  {' '.join(cmd)}\n"
                         f"{proc.stdout[-4000:]}{proc.stderr[-4000:]}")


def _generate(venv: pathlib.Path, src: pathlib.Path, out: pathlib.Path) -> None:
    """Run the rosidl generators (their Python APIs; the ``rosidl`` CLI refuses to load its
    extensions in these venvs: each is registered twice, by two dist-infos)."""
    from rosidl_generator_c.cli import GenerateC
    from rosidl_generator_py.cli import GeneratePython
    from rosidl_typesupport_c.cli import GenerateCTypesupport
    from rosidl_typesupport_fastrtps_c.cli import GenerateFastRTPSCTypesupport
    from rosidl_typesupport_introspection_c.cli import GenerateIntrospectionCTypesupport

    includes = [str(venv / "share" / dep) for dep in DEPENDENCIES]
    for dep in includes:
        if not pathlib.Path(dep).is_dir():
            raise BuildError(f"dependency interface directory {dep} is missing (is the ROS venv complete?)")
    interface = [f"{src}:msg/{MSG_NAME}.msg"]
    for name, cls in (("c", GenerateC), ("py", GeneratePython), ("typesupport_c", GenerateCTypesupport),
                      ("fastrtps_c", GenerateFastRTPSCTypesupport),
                      ("introspection_c", GenerateIntrospectionCTypesupport)):
        chatter = io.StringIO()      # progress lines and duplicate-registration warnings
        try:
            with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
                cls(name).generate(PACKAGE, interface, includes, out / name)
        except Exception as exc:  # the generators raise anything; name the step
            raise BuildError(f"rosidl generator {name!r} failed: {exc!r}\n{chatter.getvalue()[-4000:]}") from exc


def _compile(venv: pathlib.Path, gen: pathlib.Path, build: pathlib.Path) -> None:
    """Compile the generated sources into build/lib and build/py/tf2_msgs."""
    for tool in ("gcc", "g++"):
        if shutil.which(tool) is None:
            raise BuildError(f"{tool} not found on PATH: a C and a C++ compiler are needed")
    import numpy

    inc_dir = build / "include" / PACKAGE
    for part in ("c", "fastrtps_c", "introspection_c"):
        shutil.copytree(gen / part / "msg", inc_dir / "msg", dirs_exist_ok=True,
                        ignore=shutil.ignore_patterns("*.json", "*.c", "*.cpp"))
    venv_inc = venv / "include"
    incs = [f"-I{build / 'include'}", f"-I{venv_inc}"]
    incs += [f"-I{p}" for p in sorted(venv_inc.iterdir()) if (p / p.name).is_dir()]   # include/<pkg>/<pkg>/
    py_incs = [f"-I{sysconfig.get_paths()['include']}", f"-I{numpy.get_include()}"]
    lib = build / "lib"
    lib.mkdir(parents=True, exist_ok=True)
    links = [f"-L{lib}", f"-L{venv / 'lib'}"]
    pkg = PACKAGE
    units = [  # (compiler, sources, output, extra includes, libraries)
        ("gcc", sorted((gen / "c" / "msg" / "detail").glob("*.c")), lib / f"lib{pkg}__rosidl_generator_c.so", [],
         ["geometry_msgs__rosidl_generator_c", "rosidl_runtime_c", "rcutils"]),
        ("gcc", sorted((gen / "introspection_c" / "msg" / "detail").glob("*.c")),
         lib / f"lib{pkg}__rosidl_typesupport_introspection_c.so", [],
         [f"{pkg}__rosidl_generator_c", "geometry_msgs__rosidl_typesupport_introspection_c",
          "geometry_msgs__rosidl_generator_c", "rosidl_runtime_c"]),
        ("g++", sorted((gen / "fastrtps_c" / "msg" / "detail").glob("*.cpp")),
         lib / f"lib{pkg}__rosidl_typesupport_fastrtps_c.so", [],
         [f"{pkg}__rosidl_generator_c", "geometry_msgs__rosidl_typesupport_fastrtps_c",
          "geometry_msgs__rosidl_generator_c", "rosidl_typesupport_fastrtps_c", "rosidl_typesupport_fastrtps_cpp",
          "fastcdr", "rmw", "rosidl_runtime_c"]),
        ("g++", sorted((gen / "typesupport_c" / "msg").glob("*.cpp")), lib / f"lib{pkg}__rosidl_typesupport_c.so", [],
         [f"{pkg}__rosidl_generator_c", "rosidl_typesupport_c", "rosidl_runtime_c"]),
        ("gcc", sorted((gen / "py" / "msg").glob("*_s.c")), lib / f"lib{pkg}__rosidl_generator_py.so", py_incs,
         [f"{pkg}__rosidl_typesupport_c", f"{pkg}__rosidl_generator_c", "geometry_msgs__rosidl_generator_py",
          "geometry_msgs__rosidl_generator_c", "rosidl_runtime_c"]),
        ("gcc", [gen / "py" / f"_{pkg}_s.ep.rosidl_typesupport_c.c"],
         build / "py" / pkg / f"{pkg}_s__rosidl_typesupport_c.so", py_incs,
         [f"{pkg}__rosidl_generator_py", f"{pkg}__rosidl_typesupport_c", f"{pkg}__rosidl_generator_c", "rmw",
          "rosidl_runtime_c", "rcutils"]),
    ]
    for compiler, sources, output, extra, libs in units:
        if not sources:
            raise BuildError(f"the generators wrote no sources for {output.name}")
        output.parent.mkdir(parents=True, exist_ok=True)
        std = ["-std=c++17"] if compiler == "g++" else []
        _run([compiler, "-shared", "-fPIC", "-O2", *std, *incs, *extra, *map(str, sources), "-o", str(output),
              *links, *[f"-l{name}" for name in libs]], f"compiling {output.name}")


def _assemble_python(gen: pathlib.Path, build: pathlib.Path) -> None:
    pkg_dir = build / "py" / PACKAGE
    (pkg_dir / "msg").mkdir(parents=True, exist_ok=True)
    (pkg_dir / "__init__.py").write_text('"""tf2_msgs (TFMessage only), built by scripts/build_tf2_msgs.py."""\n')
    for py in (gen / "py" / "msg").glob("*.py"):
        shutil.copy2(py, pkg_dir / "msg" / py.name)


def _replace(src: pathlib.Path, dst: pathlib.Path) -> None:
    """Copy src to dst through a rename: a running process that has the old library mapped
    keeps its file (overwriting it in place would crash that process)."""
    tmp = dst.with_name(f".{dst.name}.{os.getpid()}.new")
    shutil.copy2(src, tmp)
    os.replace(tmp, dst)


def _site_packages(venv: pathlib.Path) -> pathlib.Path:
    return pathlib.Path(sysconfig.get_paths(vars={"base": str(venv), "platbase": str(venv)})["purelib"])


def _install(venv: pathlib.Path, src: pathlib.Path, gen: pathlib.Path, build: pathlib.Path, stamp: str) -> None:
    site = _site_packages(venv)
    for so in (build / "lib").glob("*.so"):
        _replace(so, venv / "lib" / so.name)
    target = site / PACKAGE
    staged = site / f".{PACKAGE}.{os.getpid()}.new"
    shutil.copytree(build / "py" / PACKAGE, staged)
    shutil.rmtree(target, ignore_errors=True)       # unlinks: a loaded extension stays mapped
    os.replace(staged, target)
    (target / OWNER_MARK).write_text("generated and compiled by scripts/build_tf2_msgs.py\n")
    share = venv / "share" / PACKAGE
    (share / "msg").mkdir(parents=True, exist_ok=True)
    shutil.copy2(src / "msg" / f"{MSG_NAME}.msg", share / "msg")
    shutil.copy2(gen / "c" / "tmp" / "msg" / f"{MSG_NAME}.idl", share / "msg")
    shutil.copy2(gen / "c" / "msg" / f"{MSG_NAME}.json", share / "msg")
    (share / "package.xml").write_text(
        '<?xml version="1.0"?>\n<package format="3">\n  <name>tf2_msgs</name>\n  <version>0.0.0</version>\n'
        '  <description>TFMessage only, generated locally (no wheel exists for the pip-installed Jazzy)'
        '</description>\n  <maintainer email="none@example.invalid">swarm-irl</maintainer>\n'
        '  <license>Apache-2.0</license>\n  <member_of_group>rosidl_interface_packages</member_of_group>\n'
        '</package>\n')
    inc = venv / "include" / PACKAGE
    shutil.rmtree(inc, ignore_errors=True)
    shutil.copytree(build / "include" / PACKAGE, inc / PACKAGE)
    index = venv / "share" / "ament_index" / "resource_index"
    for kind, content in (("packages", ""), ("rosidl_interfaces", f"msg/{MSG_NAME}.idl\nmsg/{MSG_NAME}.msg\n")):
        (index / kind).mkdir(parents=True, exist_ok=True)
        (index / kind / PACKAGE).write_text(content)
    (share / STAMP_NAME).write_text(stamp)


def _verify(venv: pathlib.Path) -> None:
    """A fresh interpreter of the venv imports the package, serializes and decodes a message."""
    code = ("from rclpy.serialization import serialize_message, deserialize_message\n"
            "from tf2_msgs.msg import TFMessage\nfrom geometry_msgs.msg import TransformStamped\n"
            "t = TransformStamped(child_frame_id='b'); t.transform.translation.x = 1.5\n"
            "m = deserialize_message(serialize_message(TFMessage(transforms=[t])), TFMessage)\n"
            "assert m.transforms[0].child_frame_id == 'b' and m.transforms[0].transform.translation.x == 1.5, m\n")
    env = {k: v for k, v in os.environ.items() if k != "_ROS_WHEELS_BOOTSTRAP_COMPLETE"}
    _run([str(venv / "bin" / "python"), "-c", code], "checking the installed tf2_msgs", env=env)


def build(venv: pathlib.Path, force: bool) -> str:
    """Build and install; returns what was done."""
    stamp = hashlib.sha256(pathlib.Path(__file__).read_bytes()).hexdigest()
    share = venv / "share" / PACKAGE
    site = _site_packages(venv)
    ours = (site / PACKAGE / OWNER_MARK).is_file()
    if (site / PACKAGE).exists() and not ours:
        return f"{site / PACKAGE} exists and was not built by this script: left as it is"
    if ours and not force and (share / STAMP_NAME).is_file() and (share / STAMP_NAME).read_text() == stamp:
        return "up to date"
    with tempfile.TemporaryDirectory(prefix="tf2_msgs_build_") as tmp:
        root = pathlib.Path(tmp)
        src, gen, bld = root / PACKAGE, root / "gen", root / "build"
        (src / "msg").mkdir(parents=True)
        (src / "msg" / f"{MSG_NAME}.msg").write_text(MSG_DEFINITION)
        _generate(venv, src, gen)
        _compile(venv, gen, bld)
        _assemble_python(gen, bld)
        _install(venv, src, gen, bld, stamp)
    _verify(venv)
    return "built and installed"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--venv", type=pathlib.Path, default=pathlib.Path(sys.prefix),
                        help="the venv to install into (default: the running interpreter's)")
    parser.add_argument("--force", action="store_true", help="rebuild even when up to date")
    args = parser.parse_args()
    venv = args.venv.absolute()
    os.environ.setdefault("AMENT_PREFIX_PATH", str(venv))   # the generators find their templates by it
    try:
        result = build(venv, args.force)
    except BuildError as exc:
        print(f"[build_tf2_msgs] FAILED: {exc}", file=sys.stderr)
        return 1
    print(f"[build_tf2_msgs] {PACKAGE}: {result} ({venv})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
