"""FMU entry scripts, one per component: each defines one ComponentSlave subclass named like the
FMU's model. The builder bundles them with the code they import (``fmus.bundle``): their
imports of ``components`` and ``fmus`` are rewritten to the FMU's own copy."""
