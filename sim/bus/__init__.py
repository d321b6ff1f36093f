"""The bus ends of the simulated modules: a server on any python-can bus, the in-process pair, the
overlapped step."""
