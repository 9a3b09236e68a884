"""components/vtm: the one vorticity solver shared by W (rotor wake) and V (interacting vortex).

Grid and exchange lattice (grid), WAF transport (transport, _waf_kernels), free-space velocity
(velocity), interpolation, Biot-Savart with treecode (biot_savart), lattice restriction and
prolongation (lattice_transfer), finite differences (differences), blade-vorticity deposition
(deposition) and the VTK writer (vtk).
"""
