"""The vehicle runtime: the 50 Hz session loop, the WebSocket fan-out, the session manager."""
