"""The REST and WebSocket API (OpenAPI at /docs)."""
