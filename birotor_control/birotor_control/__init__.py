"""Control laws and flight software of birotor.

The birotor emergency controller (backstepping, Lippiello et al. 2014), the nominal
four-rotor controller, and the fault injector / mode manager.
"""
