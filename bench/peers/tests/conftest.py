"""Tests of bench/peers, run by the peers environment's pytest (tests/bench/test_peers.py
builds that environment and starts them); bench/ goes on sys.path so `peers` imports."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
