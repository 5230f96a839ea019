"""Controllers: one law (10), many data. :mod:`.registry` names them (one module per family: :mod:`.taylor_adaptive`,
:mod:`.robust`, :mod:`.slotine_li`, :mod:`.pd_ff`), :mod:`.build` makes the :class:`~.design.Design` of one from a
scenario, :mod:`.lyapunov` evaluates V (18) along a run."""
