"""Controllers: one law, many data; see :mod:`.law` and :mod:`.factory`."""
