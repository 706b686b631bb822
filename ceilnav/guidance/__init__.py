"""Image-based guidance: the paper's Figure 6 state machine, camera in the loop.

The robot sees the world only through camera frames at the paper's 7 frames/s.
Every frame goes through an ``observe`` function (by default
:func:`ceilnav.vision.observe`), which returns the landmark cards in view as
observations with the blue and yellow centres ``F`` and ``B`` in the robot
frame (metres) and a ``complete`` flag (the whole card is inside the image).
A ``classify`` function (by default the package's
:class:`ceilnav.recognition.TemplateTable`) names a centred card, or rejects
it. Neither the landmark identities nor any pose of the simulator reach this
module: the route map gives the landmarks' *map* positions and orientations
only, as on the real robot.

States (Figure 6)
-----------------
``WAIT``
    Step 1: wait for a target. At power-up a landmark must be in view (the
    paper's requirement): the robot servos to it and recognises it first.
``MOVE``
    Step 2: heading ``theta = phi_i - alpha`` from the current landmark
    (section 4.1), wheel rates of eq. (10) at speed V along the route map's
    direction ``theta_g = next_hop(current, target)``. Leaving is detected as in
    section 4.1: the current card's ``||RF||_1`` grows, then the card is gone.
``ARRIVE``
    Step 3: a new card shows up, its ``||RF||_1`` shrinks and
    ``d = ||RF - RB||_1`` stays constant over consecutive frames with the card
    complete (section 4.2); the robot stops and makes the relative move of
    eqs. (11)-(13) to the card's centre, re-observing and repeating until the
    centre is within a tolerance.
``RECOGNISE``
    The centred card is classified. The expected card continues the route
    (Step 4: target reached -> ``WAIT``, otherwise -> ``MOVE``). Another card
    of the map is adopted as the current landmark (re-localisation, re-planned
    by ``next_hop``) if dead reckoning from the last landmark puts the robot
    near its map position; otherwise, or for a rejected card, the mission stops
    with a reason. A card is never ignored.

Searching (beyond the paper)
----------------------------
With ``GuidanceParams(search=SearchParams())`` the robot does not stop where
the paper's requirement or a leg's travel budget would stop it. At power-up
with no card in view it searches about its start position; a leg whose travel
budget runs out without its card (or a card lost during the relative move)
searches about the card's map position, inside the map's cards' bounding box.
The search is an expanding square spiral (:mod:`ceilnav.guidance.search`),
driven frame by frame like a leg (eq. 10) and logged in ``MOVE``; it ends when
a card is whole in view, which is then centred and named as in ``ARRIVE`` and
``RECOGNISE`` (any card of the map is adopted: the card is identified, the
estimate was what failed), and the mission continues from it; so is a known
card a leg arrives at where another was expected, however far from the
estimate. The mission ends only when the search budget is spent. Every search is recorded
(:class:`Search`, ``GuidanceResult.searches``).

Every loop is bounded: a leg that finds no landmark within its travel budget
ends with reason ``"lost"``, the servo has an iteration limit, and the number
of legs is limited. A robot with a bumper (``Frame.readings["bump"]``) also ends a
leg, ``"lost"``, as soon as it reports a contact ahead of the travel (a wall
where the leg goes; :mod:`ceilnav.guidance.search`), and a search then starts
there as after a leg that ran out of its budget. A robot whose servo drives report
an alarm (``Frame.readings["drive_fault"]``: a drive tripped by its following
error) stops at that frame, reason ``"drive_fault"``.

The robot interface
-------------------
Guidance drives any :class:`ceilnav.sim.Robot` (drive commands in, frames
out) and uses only ``step_frame`` (eq. 10 rates until the next frame),
``move`` (the eq. 12-13 relative move) and the clock, so the same code runs on
the kinematic simulator and on a physics sandbox. It never reads the
simulator's pose.

Where it believes it is comes from a :class:`ceilnav.estimation.PoseEstimator`
(by default :class:`ceilnav.estimation.DeadReckoning`): every frame goes to
its ``predict`` (odometry from the frame's ``commanded_steps``), every
recognised landmark to its ``correct`` (theta = phi_i - alpha and the
position, section 4.1). The wheel rates of eq. (10) are recomputed on every
frame from its heading, and the log records its pose on every frame. The
direction a leg drives is :func:`steer_to_card`: the route map's ``theta_g``,
or with ``GuidanceParams.steer_to_card`` the bearing to the next card's map
position (the rule the batched legs of :mod:`ceilnav.experiments.legs` share).

Leave and arrive detection
--------------------------
Between frames the robot moves by the estimate's change, so every card seen
is predicted into the next frame (fixed on the ceiling, seen from the new
estimated pose) and matched to
the nearest observation within ``track_gate_m``. The current card is followed
until no observation matches: it has left (its ``||RF||_1`` grew while it was
followed; the event records whether it did). Any other card ahead of the robot
is a candidate for the next landmark; it is *detected* on the first frame in
which it is complete, its ``||RF||_1`` fell since the previous frame and ``d``
changed by at most ``arrive_steady_tol_m`` over ``arrive_steady_frames``
consecutive complete frames. On legs shorter than the view, the next card is
detected before the current one has left; leaving is then seen during the
relative move.

References
----------
.. [1] Shih & Ku (2016), section 4 (Figure 6, Table 2, eqs. (9)-(13)),
   sections 5.2-5.3 (Figure 13).
"""


from .centring import Centring, centre_under_card, retry_profile
from .machine import Guidance
from .records import Event, GuidanceLog, GuidanceResult, Search, Snapshot
from .search import SearchParams, search_spacing_m
from .states import PAPER_STEP_EVENTS, STOP_REASONS, GuidanceParams, State
from .steering import steer_to_card
from .tracking import (
    default_classifier,
    default_observer,
    fb_norms,
    map_landmark,
    observation_alpha,
    observation_centre,
)

__all__ = [
    "State",
    "GuidanceParams",
    "SearchParams",
    "search_spacing_m",
    "Search",
    "steer_to_card",
    "Centring",
    "centre_under_card",
    "retry_profile",
    "Event",
    "Snapshot",
    "GuidanceLog",
    "GuidanceResult",
    "Guidance",
    "PAPER_STEP_EVENTS",
    "STOP_REASONS",
    "observation_centre",
    "observation_alpha",
    "fb_norms",
    "default_observer",
    "default_classifier",
    "map_landmark",
]
