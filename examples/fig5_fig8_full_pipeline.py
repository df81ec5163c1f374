"""Paper Figs. 5 and 8 (and all the others): the whole pipeline, as `ilcrot demo` runs it.

Fig. 5 needs the kinematic ILC's table before and after learning, measured again five times;
Fig. 8 needs the fast trajectory interpolated from the learned table and run on the servos.
Both come from the full run, so this example calls it and points at the two figures.

    python examples/fig5_fig8_full_pipeline.py [OUT_DIR] [SCENARIO.toml]
"""

import sys

from ilcrot.experiments.demo import run_demo
from ilcrot.experiments.scenario import default_scenario, load_scenario

# The demo's budget and trials run in a process pool, whose workers import this file again:
# the guard keeps them from starting a demo of their own.
if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "ilcrot-demo"
    scenario = load_scenario(sys.argv[2]) if len(sys.argv) > 2 else default_scenario()
    result = run_demo(scenario, out)
    print(f"Fig. 5: {result.out_dir / 'fig5_tip_paths.png'}")
    print(f"Fig. 8: {result.out_dir / 'fig8_fast_trajectory.png'}")
