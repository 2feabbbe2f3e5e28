"""Request and response bodies, one module per resource, split as ``XCreate / XUpdate / XPublic``.

Lengths in the API are millimetres (the ``sniffpath.catalog/1`` default), in the
fitting's component frame; the database and the core store metres.
"""
