"""What the arm carries: :mod:`.rigid` (a rigid load as controllers take it, KUKA's LOAD_DATA
and Universal Robots' payload) and :mod:`.bodies` (multi-body loads from a TOML file,
``--load``)."""
