"""UFL weak forms of the penalty viscoplastic flow problem (eq. 47).

``kinematics`` builds the rate of deformation and the measure of a scene (plane or
axisymmetric); ``penalty`` builds the bilinear and linear forms of eq. 47 from them.
Nothing here knows about meshes files, solvers or output.
"""
