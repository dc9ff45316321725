"""Parameters of the role logics (``roles``: paper 4.2 and 6.6, and ours) and of groups from given
trajectories (``tracks``). Names as in ``params.json`` and ``--set STAGE.FIELD``.
"""

from __future__ import annotations

from dataclasses import dataclass

from groupleader.core.params import CHOICES, _ranges, check_ranges

_ranges("roles", "state_frames:>=1 state_moving:>=0 state_moving_share:0..1 proximity:>=0 "
                 "true_member_distance:>=0 activeness_window:>=0 activeness_tolerance:>=0 exponential_window:>=1 "
                 "exponential_tau:>=0 ours_latency:>=0 ours_history:>=1 ours_velocity_frames:>=2 "
                 "ours_min_speed:>=0 ours_onset_move:>=0 ours_onset_rest:>=0 ours_onset_tie:>=0 "
                 "ours_near:>=0 ours_personal:>=0 ours_height_ratio:>=1 "
                 "ours_velocity_rel:>=0 ours_keep_apart:>=0 ours_cohesion_window:>=1 ours_affinity:0..1 "
                 "ours_min_common:>=0 ours_cam_speed_ratio:>0 ours_front_share:0..1 "
                 "ours_primary_margin:>=0 "
                 "ours_turn_height:>=0")
_ranges("tracks", "body_height:>0 units_per_metre:>0 box_aspect:>0 max_gap:>=1 motion_share:>=0 fps:>0 "
                  "sample_seconds:>=0 "
                  "pair_near:>=0 pair_walk:>=0 pair_velocity_rel:>=0 pair_velocity_abs:>=0 pair_velocity_window:>0 "
                  "pair_share:0..1 pair_min_seconds:>=0 pair_close:>=0 pair_far_seconds:>=0 "
                  "pair_wide_near:>=0 pair_wide_seconds:>=0 pair_wide_share:0..1 "
                  "pair_learned_reach:>0 pair_learned_wide:>0 pair_learned_lag:>=0 pair_tau:0..1")

CHOICES.update({'roles.mode': ('paper', 'exponential', 'ours'), 'roles.state': ('auto', 'transitory', 'stationary'), 'tracks.groups': ('logic', 'pairs', 'learned')})


@dataclass(frozen=True)
class RoleParams:
    """Role logic (paper 4.2, Table 1; exponential motion 6.6)."""

    def __post_init__(self) -> None:
        check_ranges(self)

    #: Which logic assigns roles: ``paper`` (Table 1), ``exponential`` (6.6) or ``ours``.
    mode: str = "paper"
    #: ``auto`` decides Transitory vs Stationary from the opening frames (see ``state_frames``);
    #: ``transitory`` / ``stationary`` force it (4.2).
    state: str = "auto"
    #: Opening frames looked at to decide the state; their roles are decided once it is known.
    state_frames: int = 50
    #: A person "moving from one place to another" (4.2) has moved this many of its own box
    #: heights over the opening frames ...
    state_moving: float = 0.3
    #: ... and the video is Transitory when at least this share of the people seen there moved.
    state_moving_share: float = 0.5
    #: Potential group members are "detection boxes significantly close to each other" (Table 1):
    #: the gap between two boxes is at most this many box heights (Hall's social distance, up to
    #: ~2 m for ~1.7 m people, is about 1.2 heights; we take the personal-social boundary).
    proximity: float = 0.75
    #: The True Member filter (4.2) accepts a box overlapping a role-assigned box "or, failing
    #: that", one whose gap to such a box is at most this many box heights.
    true_member_distance: float = 0.5
    #: "A 25 frame rate sampling is applied for detection and elimination of possible false
    #: positives" (4.2): the activeness filter runs every this many frames (0 disables).
    activeness_window: int = 25
    #: A box attribute (Δx, Δy, x, y, tag) counts as changed when it moves by more than this (px).
    activeness_tolerance: float = 0.0
    #: 6.6: "The exponential analysis is made every 50 frames".
    exponential_window: int = 50
    #: Vote weight exp(-(age in frames) / tau) inside a window, so recent evidence counts
    #: exponentially more; 0 gives the plain count ("the most targeted role", 6.6).
    exponential_tau: float = 25.0
    # --- ``--roles ours`` (groupleader/roles/ours.py and its parts ours_*.py; ours). Distances and speeds are in
    # units of the person's box height (Hall's proxemics scaled by body height); "tuned" = chosen
    # on synthetic seeds 0-2 and the real sequences (docs/notebook/2026-12-17-lab-notebook.md "Role logics compared").
    #: Hindsight: frame t is released once frame t + latency is seen, with roles decided on all
    #: evidence so far (paper 6.5: roles need "a while longer" of observation). 2 s at 25 fps.
    ours_latency: int = 50
    #: Samples kept per person and horizon (frames) of the decayed scores: bounds memory. A person
    #: unseen this many frames is forgotten (at least ``ours_latency`` + 1, so pending frames keep
    #: their roles).
    ours_history: int = 150
    #: Velocity = least-squares slope of the box centre over this many frames (so is the early
    #: speed after a walking onset, the cameraman's sprint of 6.4); HOG boxes jitter
    #: ~5 px, which a 12-frame fit brings under 0.6 px/frame (walking here: 1.6-2.6 px/frame).
    ours_velocity_frames: int = 12
    #: Moving = faster than this many heights/frame (0.8 px/frame for a 200 px person; a tour's
    #: 0.7 m/s is ~0.016 h/frame at 25 fps).
    ours_min_speed: float = 0.004
    #: Onset: the box centre has moved this many heights from where it was first seen (tuned).
    ours_onset_move: float = 0.15
    #: ... and the onset is the last sighting within this many heights of that place (HOG boxes
    #: jitter by ~0.03 heights).
    ours_onset_rest: float = 0.06
    #: Two onsets within this many frames are simultaneous (the paper's Video 3: no initiator).
    ours_onset_tie: int = 3
    #: Near: bottom-centre distance at most this many mean heights, about 1.5 m for 1.7 m people
    #: (Hall's personal distance ends at 1.2 m; annotations/PROTOCOL.md R1 uses 1.5 m). Walking
    #: together, standing together (``ours_standing_links``) and a member closing in on the group
    #: are all judged at this distance: ``ours_social`` (1.25 heights, Hall's social distance, for
    #: the last two) went in the third pass of docs/notebook/2026-12-24-fewer-knobs.md, where
    #: judging them at 0.9 lost nothing on the suite's report split.
    ours_near: float = 0.9
    #: ... and no more than ``ours_primary_margin`` times as far apart as either of them is from
    #: another companion seen on the frame (linked to them, or near and co-moving now): near is
    #: also judged against the group's own spacing (``ours_links._spaced_out``). Without it a
    #: passer-by walking in step 0.8 heights beside a pair 0.3 apart on PETS09-S2L1 joined the
    #: pair and led it. A ratio of 2-3 gave the same answers on the tuning split (role replay),
    #: 1.5 split PETS09-S3-MF1's guided group, 3.5 kept the passer-by
    #: (docs/notebook/2026-12-24-passer-by.md); it is the margin by which one choice outweighs
    #: the next, so it is ``ours_primary_margin`` (2), not a field of its own.
    #: ... but a pair within this many mean heights is never too far apart for its group: the
    #: outer edge of Hall's personal distance, 1.2 m, at which friends walk (Hall 1966, "The
    #: Hidden Dimension"; 0.7 heights for 1.7 m people). Without it a friend 0.55 heights beside
    #: a couple walking arm in arm 0.2 apart was left out of their group (tests/test_roles_ours.py);
    #: 0.4-0.8 gave the tuning split's answers, 0.9 (``ours_near``) turns the test off; on
    #: trajectories labelled by others (``benchmarks/groups.py``, the ``ours`` logic) 0 instead of
    #: 0.7 lowers UCY Zara01's pairwise F1 0.894 -> 0.881 (docs/notebook/2026-12-24-passer-by.md).
    ours_personal: float = 0.7
    #: ... and box heights within this ratio (people at other depths are not together): heights
    #: and image speeds for another depth (``_one_depth``).
    ours_height_ratio: float = 1.4
    #: Co-moving: velocity difference at most max(``ours_min_speed``, this x mean speed),
    #: heights/frame (below walking speed a velocity is HOG's jitter, so that is the floor).
    ours_velocity_rel: float = 0.6  # tuned: 0.35 splits the PETS file (7 fps, noisy velocities)
    #: Pair affinity = share of the last this-many common frames the two were near and co-moving.
    ours_cohesion_window: int = 75
    #: Affinity needed for a group link, and common frames needed before it counts.
    ours_affinity: float = 0.4  # tuned (0.35-0.5 tried)
    ours_min_common: int = 8
    #: Cameraman rule (6.4), leading: onset ``ours_onset_tie`` frames before the group's others
    #: and an early speed this many times theirs or more ("starts moving earlier than the leader
    #: and even faster"). Trailing: onset ``ours_velocity_frames`` (0.5 s at 25 fps) or more after
    #: the leader's and last in line (members here follow 4-9 frames after the guide; two onsets
    #: closer than one velocity window are not told apart by the velocities they are measured
    #: with). Folding it into ``ours_height_ratio`` (1.4) changed no run of the suite or of the
    #: synthetic seeds 10-12 and 100/101, but lost a cameraman filmed from a driving robot
    #: (synthetic seed 111, never tuned on: 100 -> 25 %), whose early speed is 1.25-1.4 times
    #: the group's there: kept.
    ours_cam_speed_ratio: float = 1.25
    #: Front-most in the walking direction (PROTOCOL.md R3), with the runner-up walking behind,
    #: not beside (``ours_primary_margin``), on at least this share of the frames on which that
    #: person was judged with the group = leader; on video and on trajectories alike. (A share of
    #: the frames the longest-judged member has seen instead lost PETS09-S3-MF1 copies 1-7 points:
    #: docs/notebook/2026-12-24-fresh-replay.md.) A lead of a quarter height along the
    #: walk, asked besides until docs/notebook/2026-12-24-fewer-knobs.md "Fifth pass", changed
    #: no answer on the suite, the synthetic or the moving-camera runs at 0: removed.
    ours_front_share: float = 0.6
    #: Two clusters of people merge into one group when at least this share of their pairs
    #: seen together are linked (average linkage; 0 would chain them by any single link).
    ours_group_linkage: float = 0.5
    #: How many times one choice must outweigh the next to win, for the three rules that pick
    #: one of two (ours; one ratio since docs/notebook/2026-12-24-fewer-knobs.md "Second pass",
    #: where all three were 2 and the fold changed no suite table). (1) The group carrying the
    #: roles keeps them until another has been together this many times as many frames per pair
    #: (hysteresis; without it the suite's --fast report split loses 0.8, same note). (2) The
    #: front-most person leads only while the runner-up walks behind, not beside: along the two's
    #: own heading the lead is at least this many times their sideways offset (PROTOCOL.md R4: a
    #: pair abreast has no leader). 2 (a 27 degree cone behind the leader) lies between the
    #: labelled leaders' median ratios on the GT boxes of the four real sequences (3.6-6.7) and
    #: the abreast pair's of PETS09-S2L1 (1.1-1.9 while one of them looks ahead); tuning split,
    #: docs/notebook/2026-12-24-multi-group.md. (3) The top gesturer's share over the second's.
    #: (4) A pair within ``ours_near`` is linked only while no more than this many times as far
    #: apart as either is from another companion (``ours_personal`` above). 0: all four off.
    ours_primary_margin: float = 2.0
    #: Identity (ours): a track id keeps its person while its box's foot stays within this many
    #: heights of where that person should be (last foot + velocity x frames since); a bigger
    #: jump is the greedy matcher taking another person's box.
    ours_jump: float = 0.6
    #: A new (or jumped) track id continues a person unseen for at most this many frames whose
    #: predicted foot is within ``ours_stitch`` heights: one person split into two track ids.
    #: 25 (1 s at 25 fps). Stricter than ``ours_jump`` on purpose: giving a lost person to a new
    #: id needs more than an id keeping its own (hysteresis). Folded into ``ours_jump`` (0.6 for
    #: both) it cost the fresh report split 2.3 points every frame (90.5 -> 88.2, cells -34 to +30;
    #: docs/notebook/2026-12-24-fewer-knobs.md, fourth pass): kept.
    ours_stitch_gap: int = 25
    ours_stitch: float = 0.5
    #: A track id seen on the frame before whose foot is within ``ours_onset_rest`` heights (HOG's
    #: jitter of one place, as for the onset; 0.1 before the second pass of
    #: docs/notebook/2026-12-24-fewer-knobs.md, which changed no report-split mean by more than +0.24) of
    #: where its person should be, and that has carried that person ``ours_min_common`` frames,
    #: keeps her whatever the box height: the foot's image row fixes the depth on a ground plane,
    #: HOG's box of one body jumps by 20-40 % in height between frames (a partial body at another
    #: pyramid level), and a walker's boxes shrink and grow with depth faster than the median of
    #: the whole history follows (ours: docs/notebook/2026-12-17-lab-notebook.md "Role stability: a box that shrinks,
    #: a box that turns back"; docs/notebook/2026-12-24-mirror-invariance.md: one partial-body box
    #: split a leader in two on a mirrored TUD-Stadtmitte). A stitch just made stays on trial: its
    #: first height mismatch is what undoes a wrong one. This replaces ``ours_recent_boxes`` (the
    #: median of the last 12 heights), which bought nothing once it was in (same note).
    #: A track id whose box would continue its person starts a new one when the box height
    #: differs from the person's median by more than this factor and the person's velocity over
    #: the last ``ours_velocity_frames`` frames points back against the one over the frames
    #: before (negative cosine: more than 90 degrees apart), both walking: at a crossing or the image edge
    #: the tracker's box slides onto someone walking the other way at another depth, while a
    #: person who turns back keeps their height (ours: same section). The factor is widened by
    #: the track's own height noise (median relative change between sightings): a ratio within
    #: HOG's noise of it split a person on a mirror and not on the original
    #: (docs/notebook/2026-12-24-mirror-2.md). 0: off.
    ours_turn_height: float = 1.25
    #: Front-most is judged only on frames where at least this share of the group is in view
    #: (ours): walking ahead of a trailer once the one in front has left the view or is missed
    #: by the detector says nothing about who leads; counting those frames made the second of
    #: a pair the leader, back to the frames where the first still walked ahead of him
    #: (docs/notebook/2026-12-17-lab-notebook.md "Role stability: evidence only once walking directions are known").
    ours_front_quorum: float = 0.67
    #: Two people standing within ``ours_near`` of each other count as linked on that frame
    #: (a group listening to its guide). False: those frames are no evidence either way, so
    #: only walking together links; on surveillance trajectories
    #: strangers wait side by side (ours: measured in docs/notebook/2026-12-17-lab-notebook.md "Groups on
    #: trajectories: standing people and the person tracker on video").
    ours_standing_links: bool = True
    #: A linked pair that keeps walking in step (velocities within the ``ours_velocity_rel``
    #: tolerance) further apart than ``ours_near`` but within this many mean heights gives no
    #: evidence either way on those frames, so its link holds while the pair stays in step; 0:
    #: such frames count against the link. 2 heights (about 3.5 m) is the outer edge of Hall's
    #: social distance (Hall 1966, "The Hidden Dimension": 1.2-3.7 m). Without it a file of visitors that
    #: stretches behind its guide splits wherever the detector found the tail late, since the
    #: few near frames are outweighed by the in-step frames further apart (ours: measured in
    #: docs/notebook/2026-12-17-lab-notebook.md "Role stability: a file that stretches").
    ours_keep_apart: float = 2.0
    # The stale-link rule (no field of its own). A link to a person unseen for more than ``ours_stitch_gap`` frames (no longer one a new
    # track id would continue) stops joining groups once
    # another companion linked to that person is seen more than ``ours_keep_apart`` from this
    # one and nearer to where the person was last seen. A pair is judged only on frames where
    # both are seen, so without it a stranger who walked beside one of a pair for a few
    # seconds stays in their group for as long as HOG misses that one (``ours_history``, 150
    # frames), however far he walks from the other (ours: PETS09-S2L1's person 13, a member on
    # frames 75-300; docs/notebook/2026-12-17-lab-notebook.md "Role stability: a stranger kept in a group by a link
    # nobody can check"; 10-75 give 85.9-86.9 % on that sequence every frame, no cliff). A
    # pair whose partner has no other companion keeps its link: nobody seen contradicts it.
    # Once contradicted, a link stays so until that person is seen again (judged afresh on
    # every frame, it came back on each frame HOG missed the companion; docs/notebook/2026-12-24-mirror-2.md).
    # ``ours_stitch_gap`` 0: off (``ours_stale_link``, also 25, until the second pass of
    # docs/notebook/2026-12-24-fewer-knobs.md: the fold changed no suite run).


@dataclass(frozen=True)
class TracksParams:
    """``groupleader analyze-tracks``: given trajectories in, the matching-free stages (activeness
    filter, role and group logic) run on boxes made from them (ours; no video)."""

    #: Assumed standing height of a person on ground-plane input (m), the unit the role logics
    #: measure distances in. Pheasant and Haslegrave 2006, "Bodyspace" (3rd ed.), anthropometric
    #: tables: British adults 19-65 have mean stature about 1.75 m (men) and 1.62 m (women); 1.7 m
    #: is about their mean, and the figure the proxemics comments in ``RoleParams`` assume.
    body_height: float = 1.7
    #: Ground-plane input without a homography: metres are multiplied by this to make the
    #: pixel-like unit of the synthesised boxes (100: centimetres, so a 1.7 m person is a 170-unit
    #: box and the pixel tolerances of the logics see about a centimetre).
    units_per_metre: float = 100.0
    #: Synthesised box width / height: the 64x128 HOG person window (Dalal and Triggs 2005,
    #: "Histograms of oriented gradients for human detection") is 0.5.
    box_aspect: float = 0.5
    #: Fill the frames between two samples of a person by straight lines, so the logics (whose
    #: windows count frames of a video) see every video frame; OpenTraj annotates every 6th or 10th.
    interpolate: bool = True
    #: ... but only across gaps of at most this many frames (a longer gap is a person who left).
    max_gap: int = 20
    #: Per-box motion share substitute (trajectories have no pixels): the share of a box a
    #: rigid box shifted by d units changes, about 2 d / w (a leading and a trailing strip), capped
    #: at 1. A box counts towards the paper's motion box (4.1) when its share is at least this.
    motion_share: float = 0.02
    #: Frame rate of the file's frame numbers (frames.csv time_ns, and the seconds of
    #: ``groups=pairs``). OpenTraj: 25 for BIWI Hotel and UCY Zara01, 15 for BIWI ETH (its
    #: 0.4 s annotation step is 6 frames).
    fps: float = 25.0
    #: obsmat input: the time between a person's two annotated samples; when > 0 the frame rate
    #: is the median frame step divided by it, instead of ``fps`` (BIWI and UCY annotate every
    #: 0.4 s, on 15 and 25 fps videos: Pellegrini et al. 2009, "You'll never walk alone", info.txt
    #: of the ETH and Hotel sequences). ``--pedestrians`` sets 0.4 unless ``tracks.fps`` is given.
    sample_seconds: float = 0.0
    #: Who decides the groups: ``logic``, the role logic frame by frame; ``pairs``, each pair
    #: judged on all its common time in the file (``groupleader.roles.ours_groups``; ours:
    #: measured in docs/notebook/2026-12-17-lab-notebook.md "Groups on trajectories: pairs in a crowd"), which then
    #: also names the roles. ``analyze-tracks --pedestrians`` sets ``pairs``. ``learned``: as
    #: ``pairs``, with the links of a fitted pair classifier (``pair_model`` below; ours:
    #: measured in docs/notebook/2026-12-17-lab-notebook.md "Groups on trajectories: a pair classifier learned on
    #: other sequences", where held out it does not beat ``pairs``).
    groups: str = "logic"
    #: ``groups=pairs``: walking together = within this many body heights of each other
    #: (0.88 x 1.7 m = 1.5 m, Hall's 1966 "The hidden dimension" personal distance, far phase,
    #: 0.75-1.2 m, plus the spread of groups of 3-6 in a crowd; ours: measured in
    #: docs/notebook/2026-12-17-lab-notebook.md "Groups on trajectories: pairs in a crowd") ...
    pair_near: float = 0.88
    #: ... on frames on which either walks faster than this (heights/s; 0.18 x 1.7 m = 0.3 m/s,
    #: a quarter of the 1.2-1.4 m/s of free walking, Knoblauch et al. 1996, "Field studies of
    #: pedestrian walking speed and start-up time") ...
    pair_walk: float = 0.18
    #: ... with velocities differing by at most this share of their mean speed, or
    #: ``pair_velocity_abs`` heights/s when that is more (ours: 0.5-0.8 measured alike) ...
    pair_velocity_rel: float = 0.8
    pair_velocity_abs: float = 0.18
    #: ... velocities from the displacement over this many seconds (two 0.4 s annotation steps);
    pair_velocity_window: float = 0.8
    #: linked when together on at least this share of the common walking time (ours: measured) ...
    pair_share: float = 0.7
    #: ... and together for at least this many seconds (five 0.4 s samples; ours: measured) ...
    pair_min_seconds: float = 2.0
    #: ... or, for a pair whose median distance while together is over this many heights
    #: (0.59 x 1.7 m = 1.0 m, inside Hall's personal distance, far phase, 0.75-1.2 m), for at
    #: least ``pair_far_seconds`` (ours: strangers in step at 1.1-1.5 m for 2-8 s; measured in
    #: docs/notebook/2026-12-17-lab-notebook.md "Groups on trajectories: pairs in a crowd").
    pair_close: float = 0.59
    pair_far_seconds: float = 6.0
    #: A wide tier for people the tiers above leave alone: a person with no link of their own
    #: joins another person or group when, on at least ``pair_wide_share`` of the common walking
    #: time and for ``pair_wide_seconds`` at least, one member walks within this many heights at
    #: the velocity tolerance above; it never merges two groups of the tiers above (0 = off).
    #: Ours: groups of 3-6 in a crowd keep 1.5-2.5 m apart while walking for 10 s and more, two
    #: groups abreast or a stranger in their flow for that long would be merged by a wide link
    #: between groups (measured in docs/notebook/2026-12-17-lab-notebook.md "Groups on trajectories: groups that
    #: walk apart"); 1.47 x 1.7 m = 2.5 m is past Hall's 1966 ("The hidden dimension") social
    #: distance, close phase (1.2-2.1 m), so only the long time in step tells.
    pair_wide_near: float = 0.0
    pair_wide_seconds: float = 11.0
    pair_wide_share: float = 0.7
    #: ``groups=learned``: a logistic-regression pair classifier (``groupleader.roles.pair_model``)
    #: on per-pair features (``groupleader.roles.pair_features``) links a pair at probability
    #: ``pair_tau`` or more. Candidates: pairs that come within this many heights once
    #: (1.76 x 1.7 m = 3.0 m, past Hall's 1966 "The hidden dimension" social distance, close
    #: phase, 1.2-2.1 m; ours: ETH's spread groups keep 1.5-2.5 m, measured in
    #: docs/notebook/2026-12-17-lab-notebook.md "Groups on trajectories: groups that walk apart") ...
    pair_learned_reach: float = 1.76
    #: ... the wide feature's distance (heights; 2.5 m, the wide tier's, same section) ...
    pair_learned_wide: float = 1.47
    #: ... and the longest delay of the time-lagged direction correlation (s). Nagy, Akos, Biro
    #: and Vicsek 2010 ("Hierarchical group dynamics in pigeon flocks", Nature) find leaders'
    #: delays of up to about 1 s among pigeons; 2 s covers a walker one or two steps behind.
    pair_learned_lag: float = 2.0
    #: The model file ("" = the one shipped in the package, fitted on BIWI ETH, BIWI Hotel and
    #: UCY Zara01; it records how) and the link threshold (0 = the one stored with the model).
    pair_model: str = ""
    pair_tau: float = 0.0

    def __post_init__(self) -> None:
        check_ranges(self)
