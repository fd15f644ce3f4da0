"""Tests of the user-facing simulator APIs: Gymnasium/PettingZoo wrappers, rendering, demo."""
