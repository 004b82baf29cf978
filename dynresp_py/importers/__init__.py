"""Importers: Nastran / ZAERO jobs and their modes and matrices -> this project's deck.

The chain is ``job text -> RawCards (deck/parser.py) -> ImportedModel (importers/model.py)
-> deck text (importers/writer.py)``. Readers by format: :mod:`.nastran` (bulk data,
coordinate systems), :mod:`.op2` and :mod:`.op4` (binary, through pyyeti), :mod:`.f06`
(printed modes), :mod:`.dmig`, :mod:`.zaero`, :mod:`.f06_flutter` (FLUTTER SUMMARY tables).

Layer 3 (tests/test_layers.py): imported within ``importers`` and by model, result and the layers above.
"""
