"""UFL weak forms of the viscoplastic flow problem (eq. 47), with nothing of meshes or solvers.

``kinematics`` builds the rate of deformation and the volume weight of a scene (plane or
axisymmetric); ``terms`` the named terms of the balances and their quadrature rules;
``penalty`` (eq. 47) and ``mixed`` (its mixed form, the solver's residual) sum those terms.
"""
