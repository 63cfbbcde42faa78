# tests for worker/
