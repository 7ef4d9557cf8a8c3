"""Multi-stage jobs that chain the library's stages: recordings -> datasets -> models -> reports."""
