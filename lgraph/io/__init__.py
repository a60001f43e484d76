"""The io wing: graphs in and out of files, and the named things a user can load.

:mod:`lgraph.io.netlist` reads and writes netlists (TOML, ``docs/netlist.md``), with
:mod:`lgraph.io.subsystems` flattening subsystems and :mod:`lgraph.io.netlist_write` writing a
graph back; :mod:`lgraph.io.gallery` lists the shipped examples; :mod:`lgraph.io.prebuilt`
loads prebuilt systems through the ``lgraph.systems`` entry points, and
:mod:`lgraph.io.entrypoints` loads entry points with errors that name them.

Layer: above the formulation wing (``docs/architecture.md``, "Layers").

Examples
--------
>>> from lgraph.io import gallery, netlist
>>> "line_tank" in gallery.names()
True
>>> len(netlist.loads(gallery.text("line_tank")).graph.elements)
5
"""
