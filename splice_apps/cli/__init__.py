"""The ``splice`` command line, a thin layer over the library API."""
