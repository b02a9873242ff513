"""Pure maths: SRBF lights, sphere sampling, rotation and the inverse-lighting solver.

Nothing here imports I/O, rendering or UI code.
"""
