"""The ground station: a local web page to watch and steer a patrol (see server.py)."""
