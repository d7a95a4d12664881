"""The HTTP API: routers (app/api/routes/), schemas, dependencies and middleware."""
