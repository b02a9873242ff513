"""The designer's local server: HTTP + WebSocket in front of a Design (docs/protocol.md)."""
