"""Suite-wide test setup: isolate every test process's ROS 2 graph from other graphs on the machine."""
import os
import tempfile

# A per-process domain keeps concurrently running test sessions (and any other ROS graph on
# this machine) from discovering each other; localhost-only discovery keeps traffic local.
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 200))
# pytest-xdist workers (scripts/test.sh runs two) inherit the controller's domain: each takes
# the next ones, so two workers' graphs never discover each other (gw0 -> domain + 1, ...).
_worker = os.environ.get("PYTEST_XDIST_WORKER", "")
if _worker.startswith("gw") and _worker[2:].isdigit() and not os.environ.get("_SWARM_TEST_WORKER_DOMAIN"):
    os.environ["ROS_DOMAIN_ID"] = str(1 + (int(os.environ["ROS_DOMAIN_ID"]) + int(_worker[2:])) % 200)
    os.environ["_SWARM_TEST_WORKER_DOMAIN"] = os.environ["ROS_DOMAIN_ID"]
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("MPLBACKEND", "Agg")
# Bench scripts run by tests write their results files into a scratch folder, not bench/results/.
os.environ.setdefault("SWARM_BENCH_RESULTS_DIR", os.path.join(tempfile.gettempdir(), f"swarm_bench_results_{os.getpid()}"))
