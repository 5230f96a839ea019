"""The paper's equations as plain array functions, compiled into the engine's kernel unchanged.

Modules: :mod:`.taylor` (the Taylor basis, the residue bounds (5), (7), (9), the Taylor shift),
:mod:`.projection` (the smooth projection (14)), :mod:`.law` (the arithmetic of law (10) and the
update (15)-(17)). They import nothing else of tvadapt.
"""
