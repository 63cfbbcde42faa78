# tests for client/
