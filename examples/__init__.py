"""The lgraph examples gallery (netlists and scripts), installed as ``lgraph.examples``.

List and write them out with ``lgraph example`` or :mod:`lgraph.io.gallery`.
"""
