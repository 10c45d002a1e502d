"""
Print the linearisation of the birotor about the steady spin (birotor_tools.stability_analysis).

Usage (from the repository root, after ``source ros_ws/env.sh``):
  python ros_ws/tools/stability_analysis.py
"""

import sys

from birotor_tools.stability_analysis import main

if __name__ == '__main__':
    sys.exit(main())
