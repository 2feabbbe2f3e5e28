"""One router per resource; :mod:`server.app` mounts them under ``/api``."""
