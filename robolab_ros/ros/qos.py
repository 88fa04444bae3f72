"""QoS profiles of the interface contract (INTERFACES.md), in one place."""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# /clock: best effort, depth 1 (a late clock tick is worthless)
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)

# The planner -> generator paths (our own topics) are sent once per goal, and "has a
# subscriber" is no proof that the generator listens (a bag recorder counts too), so they
# are latched: reliable, transient local, depth 1 -- a generator that matches late still
# gets the latest path. (The trajectory topics stay volatile, as INTERFACES.md has them: a
# transient-local subscriber would be incompatible with a volatile publisher.)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

# /route and /plan: reliable, depth 1, transient local (INTERFACES.md "Vehicle")
PLAN_QOS = LATCHED

# /diagnostics: reliable, depth 10, as diagnostic_updater publishes it
DIAGNOSTICS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
