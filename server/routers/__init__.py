"""HTTP routers, one per resource; server/app.py includes them."""
