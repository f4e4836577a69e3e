"""eyehand.loops: closed loops that join the servo laws, the arm and the vision stack.

``servo`` knows no robot and ``robot`` knows no image; the loops here combine them
(ARCHITECTURE.md: they import servo, robot and vision, never the other way round).
"""
