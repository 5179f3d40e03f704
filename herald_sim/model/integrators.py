"""
The fixed-step integrators for dy/dt = f(y): classical RK4 and the (1,1) Pade step.

The (1,1) Pade approximant of exp(hJ), applied as a linearly implicit step
(Price, Twizell & Wang 1987; Hua §2 'numerical method'):

    y_{n+1} = y_n + h (I - (h/2) J_n)^-1 f(y_n)

It is A-stable and second order; J_n is a central-difference Jacobian.  Both steps are
compiled with the right-hand side, in ``kernel.rk4_step`` and ``kernel.pade_step``;
this module only names them, and imports nothing heavy (the command line's parser
offers the names).
"""

INTEGRATORS = ('rk4', 'pade')
"""The integrators by name (``kernel.INTEGRATOR_CODES`` gives their kernel codes)."""
