"""Parameters of the tracking stages: the paper's nearest-box matching (3.2), our person tracker, the
leader's DSST (Danelljan et al. 2014), its checks and its heading (paper 5). One frozen dataclass
per stage, each field citing its source; names as in ``params.json`` and ``--set STAGE.FIELD``.
"""

from __future__ import annotations

from dataclasses import dataclass

from groupleader.core.params import CHOICES, _ranges, check_ranges

_ranges("dsst", "padding:>=0 output_sigma_factor:>0 regularization:>0 learning_rate:0..1 cell_size:>=1 "
                "n_orientations:>=1 max_chip_area:>=16 color_weight:>=0 n_scales:>=1 scale_step:>1 "
                "scale_sigma_factor:>0 scale_regularization:>0 scale_learning_rate:0..1 "
                "scale_model_max_area:>=16 scale_cell_size:>=1 refine_steps:>=0 reinit_iou:0..1 reinit_frames:>=0")
_ranges("heading", "interval:>=1 margin:>=0 torso_y:0..1 centroid_radius:>=0 axis_width:>=0 pyr_scale:(0..1) "
                   "levels:>=1 winsize:>=1 max_height:>=1 iterations:>=1 poly_n:>=3 poly_sigma:>0")
_ranges("matching", "max_distance:>0 max_missed:>=0 diff_threshold:>=0 history_length:>=0")

CHOICES.update({'heading.mode': ('centroid', 'body', 'axis')})


@dataclass(frozen=True)
class DSSTParams:
    """Leader tracker (paper 5.1): DSST, Danelljan et al., "Accurate scale estimation for robust
    visual tracking", BMVC 2014 (the paper used dlib's ``correlation_tracker``)."""

    def __post_init__(self) -> None:
        check_ranges(self)

    # Translation filter.
    padding: float = 1.0  # Danelljan 2014 s.4: patch = (1 + padding) x target; dlib: 1.4x
    output_sigma_factor: float = 1.0 / 16.0  # Danelljan 2014: Gaussian sigma = target size / 16
    regularization: float = 0.01  # lambda, Danelljan 2014; dlib regularizer_space = 0.001
    learning_rate: float = 0.025  # eta, Danelljan 2014; dlib nu_space = 0.025
    cell_size: int = 4  # HOG cell in chip pixels (fDSST, Danelljan 2017); dlib: FHOG cell 1
    n_orientations: int = 9  # unsigned gradient-orientation bins (Dalal-Triggs HOG); dlib FHOG: 31 ch
    # Padded patch resampled (aspect kept, never enlarged) to <= this many chip px, i.e. 128 cells
    # of 4x4 (ours; dlib: a 64x64 chip, stretched). An area, not a longest side: a side limit of
    # 64 left tud-stadtmitte's tall narrow people (~50x155 px) 2 cells wide and it lost the
    # occluded ones (AUC 0.161 vs dlib 0.286; 0.336-0.366 with 1536-2560 here).
    max_chip_area: int = 2048
    # Lab a*, b* cell means / 100 x this, added to the translation features, L replacing grey
    # (ours; Danelljan 2014 and dlib: grey only). Colour separates crossing pedestrians: overall
    # AUC 0.373 without, 0.387-0.412 with weights 1.5-2.5 (docs/notebook/2026-12-17-lab-notebook.md). 0 = grey only.
    color_weight: float = 2.0
    # Scale filter.
    n_scales: int = 33  # S, Danelljan 2014; dlib: 32
    scale_step: float = 1.02  # a, Danelljan 2014; dlib scale_pyramid_alpha = 1.02
    scale_sigma_factor: float = 0.25  # Danelljan 2014: sigma = sqrt(S) / 4 scale steps
    scale_regularization: float = 0.01  # lambda, Danelljan 2014; dlib regularizer_scale = 0.001
    scale_learning_rate: float = 0.025  # eta, Danelljan 2014; dlib nu_scale = 0.025
    scale_model_max_area: int = 512  # Danelljan 2014 code: scale samples resized to <= 512 px
    scale_cell_size: int = 4  # HOG cell of the scale samples (Danelljan 2014 code: 4; dlib: 4)
    scale_resample: bool = False  # learn scale from samples cut at the new scale (Danelljan's code)
    refine_steps: int = 1  # extra correlations at the estimate (ours; 0: a single one, as Danelljan, dlib)
    # Losing and re-acquiring the leader (ours; the paper keeps dlib's tracker running).
    # PSR below this = lost. Bolme et al. 2010 use 7 on raw pixels; with our features PSR < 5 flags
    # 5.6 % of the frames where the tracker is off its person (IoU < 0.1) and 1.3 % of the others
    # on the 28 real tracks of benchmarks/tracker.py; tuned with the LeaderCheckParams checks on
    # pets09-s3mf1 and tud-stadtmitte, 3 keeps PSR's false alarms out (the checks find the failures).
    psr_threshold: float = 3.0
    reinit_iou: float = 0.3  # a given leader box overlapping the tracked one less than this ...
    #: ... on this many consecutive frames re-initialises (0: never). 0 (ours: measured in
    #: docs/notebook/2026-12-17-lab-notebook.md "Leader tracker follows its leader"): the paper's 5.1 feeds the tracker
    #: the first leader box only; a leader box of the same track elsewhere is, with nearest-box
    #: matching, mostly that id handed to a neighbour (paper mode on pets09-s3mf1 0.150 -> 0.275,
    #: tud-campus 0.155 -> 0.224 mean IoU with the labelled leader; 5 before). A leader box of
    #: another track, or the track re-acquired after a loss, still re-initialises.
    reinit_frames: int = 0


@dataclass(frozen=True)
class LeaderCheckParams:
    """Leader track integrity (ours): every frame the tracked box is checked against the evidence
    the pipeline has (person boxes with their track ids, the three-frame motion mask of paper
    4.1). A correlation filter's own confidence (the PSR of Bolme et al. 2010, "Visual object
    tracking using adaptive correlation filters") stays high on a static textured background once
    the filter has adapted to it (the DSST update of Danelljan et al. 2014, "Accurate scale
    estimation for robust visual tracking", learns whatever the box holds), so it is not enough.
    Thresholds measured on the 28 real tracks of ``benchmarks/tracker.py``, tuned on
    pets09-s3mf1 and tud-stadtmitte (docs/notebook/2026-12-17-lab-notebook.md "Leader track integrity")."""

    #: A person box "covers" the tracked box when their IoU reaches this (0.3: the loose overlap
    #: of SORT-style association, Bewley et al. 2016, "Simple online and realtime tracking").
    person_iou: float = 0.3
    #: The leader's own person track is "seen elsewhere" when its box overlaps the tracked box
    #: less than this (the benchmark's failure definition, IoU < 0.1 to the truth).
    elsewhere_iou: float = 0.1
    #: A person box whose centre is within this many tracked-box heights of the tracked box's
    #: stands beside the tracked person (a shoulder width is about 0.3-0.4 heights): the
    #: leader's own track seen there does not make the verdict "elsewhere" (a missed leader's id
    #: goes to the neighbour at his shoulder; whether it slid is still tested on appearance), and
    #: an uncovered box there is not "still" (one of a standing group HOG misses beside the
    #: others, not a box left on the background). 0: no such test. On the tuning pair
    #: pets09-s3mf1 / tud-stadtmitte the leader's track was never seen closer than 0.6 heights on
    #: a frame the tracker had left him; 0.4 loses no failure frame there (0.5 one, 0.6 five).
    #: Ours: docs/notebook/2026-12-17-lab-notebook.md "Leader goals: the unseen pair and paper mode on S3-MF1".
    beside_heights: float = 0.4
    #: Lost after this many consecutive frames on which the leader's track is seen elsewhere.
    elsewhere_frames: int = 3
    #: The leader's track "jumps" (the matcher handed its id to someone else, as nearest-box
    #: matching does after a miss) when its box centre moves more than this many box heights
    #: between two of its appearances; the id is then no evidence about the leader, and its
    #: leader boxes do not pull the tracker away while the tracker passes its checks. A walker
    #: moves < 0.1 heights a frame; the matcher accepts up to 0.75 (MatchingParams.max_distance).
    #: None: off. Not applied to the Kalman person tracker's ids (``matching.kind`` kalman, the
    #: default of ``ours``): they jump only when it re-identifies the same person; on its tracks
    #: the check raised 153 false alarms on pets09-s2l1 (docs/notebook/2026-12-17-lab-notebook.md "Leader tracker
    #: follows its leader").
    jump_heights: float | None = 0.35
    #: A leader box of the same track away from the tracked box re-acquires the track only if it
    #: looks like the leader did on the first frame (DSSTTracker.similarity) at least this share as
    #: much as the tracked box does; otherwise the matcher is taken to have handed the id to a
    #: neighbour (nearest-box matching slides an id onto whoever is closest while the leader is
    #: missed) and the id stops counting as the leader's. 1.0: the better-looking box wins; 0:
    #: the leader's track always counts. Without it, id slides make "seen elsewhere" 35 % of the
    #: flags on frames where the tracker is on its person (benchmarks/tracker.py).
    appearance_ratio: float = 1.0
    #: Re-acquire from the role logic's leader box even when the checks say its id slid onto
    #: someone else (True: the role logic decides who leads; the checks only decide whether the
    #: tracked box is still on that person). False refuses a slid id's box; alone it leaves the
    #: track lost for good (paper mode pets09-s3mf1 0.275 mean IoU with the labelled leader, 46 %
    #: of the frames reported; ours 0.765 -> 0.343), with ``recover_similarity`` 0.3 it lifts
    #: paper mode there to 0.637 and keeps ours at 0.765, but 0.25 or 0.4 give 0.275 again
    #: (docs/notebook/2026-12-17-lab-notebook.md "Leader tracker follows its leader"): too narrow to be a default.
    follow_role_box: bool = True
    #: Lost after this many consecutive frames with the PSR below ``DSSTParams.psr_threshold``
    #: (1: on the first). 2 rides out the one-frame dip of an occluding passer-by in paper mode
    #: on pets09-s3mf1 (0.275 -> 0.587) but keeps `ours` there on a neighbour for 45 frames after
    #: a one-frame dip that was a real loss (0.765 -> 0.439; docs/notebook/2026-12-17-lab-notebook.md "Leader tracker
    #: follows its leader"), so 1.
    psr_frames: int = 1
    #: ... or this many when the only leader box to re-acquire from is disputed: its track id is
    #: one the checks saw slide off the leader onto someone who looks less like him, and it does
    #: not overlap the tracked box (IoU < ``DSSTParams.reinit_iou``). The tracker of paper 5.1
    #: follows its leader once chosen; a passer-by occluding him dips the PSR for one or two
    #: frames (pets09-s3mf1, paper mode: 1 below ``psr_threshold`` 3, 2 below 3.5 or 4). Ours:
    #: measured in docs/notebook/2026-12-17-lab-notebook.md "Leader goals: the unseen pair and paper mode on S3-MF1".
    psr_disputed_frames: int = 3
    #: While lost, with no leader box of the role logic to re-acquire from (or only one whose id
    #: slid onto someone else), a person box near where the track was lost that looks at least
    #: this much like the leader did on the first frame (DSSTTracker.similarity) re-initialises
    #: the tracker (the paper's 5.1 tracker keeps following its leader once chosen). None: off.
    recover_similarity: float | None = None  # off: only 0.3 of 0.2-0.5 helped (see follow_role_box)
    #: ... searched within this many box heights of the last tracked box, growing by a tenth of
    #: that per lost frame (a walker moves < 0.1 heights a frame).
    recover_heights: float = 1.0
    #: Lost after this many consecutive frames with no person box covering the tracked box and
    #: fewer than ``still_motion`` of its pixels changed (a box resting on still background).
    still_frames: int = 12  # tuned: 8-20 within 0.6 points of false alarms (docs/notebook/2026-12-17-lab-notebook.md)
    #: A still, uncovered box counts against the track only while it looks less like the leader
    #: did on the first frame than this (DSSTTracker.likeness, the box's own cells; 1.0: always
    #: counts). 0.3 (ours: docs/notebook/2026-12-17-lab-notebook.md "Leader tracker follows its leader"): where the
    #: likeness of the frames on the target (10th percentile 0.29 / 0.32) and off it (90th
    #: percentile 0.39 / 0.34) cross on the tuning pair pets09-s3mf1 / tud-stadtmitte.
    still_similarity: float = 0.3
    #: Share of the tracked box's pixels the motion mask marks changed below which it is "still".
    still_motion: float = 0.02
    #: No person box covering the tracked box counts against it (``uncovered_frames``) only
    #: while the box looks less like the leader did on the first frame than this
    #: (DSSTTracker.likeness; 1.0: always counts). A small or far person HOG never finds keeps
    #: the likeness of a person the tracker is on. 0.3: as ``still_similarity``.
    uncovered_similarity: float = 0.3
    #: Lost after this many consecutive frames with no person box covering the tracked box, moving
    #: pixels or not (HOG misses a walking person for a while; it does not miss one for ever).
    uncovered_frames: int = 50  # tuned (25: +4 points of false alarms on pets09-s3mf1)
    #: ... and after this many, whatever the box looks like (the likeness gates above bound a
    #: box that drifted onto background it learned with the leader, beside where he stood).
    #: None: no bound.
    uncovered_max_frames: int | None = 100
    #: Lost once more than this share of the tracked box lies outside the frame: the leader
    #: walked out of view, and a correlation filter's box follows him off the edge (the image is
    #: padded there) instead of stopping. None: not checked. Ours: measured in
    #: docs/notebook/2026-12-17-lab-notebook.md "Leader goals: the unseen pair and paper mode on S3-MF1".
    outside_share: float | None = 0.5
    #: The role logic has no leader once no box has carried the role ``leader`` for this many
    #: consecutive frames (one heading interval, paper 4.2/5.1), or at once when the leader's
    #: track is seen with another role; the tracker then stops.
    leader_gap: int = 25
    #: The heading is reported only while a person box covered the leader box on one of the
    #: last this-many frames (the flow of a box that is on no person is background motion).
    heading_person_frames: int = 5


@dataclass(frozen=True)
class HeadingParams:
    """Leader heading (paper 5.2): Farnebäck dense flow constrained to the leader's box."""

    def __post_init__(self) -> None:
        check_ranges(self)

    mode: str = "centroid"  # paper 5.2 option (c), chosen there; also "body" (a), "axis" (b)
    interval: int = 25  # frames averaged, the paper's 25-frame sampling (4.2, 5.1)
    margin: float = 0.1  # ROI = box grown by this fraction per side, so the flow sees context
    torso_y: float = 0.4  # torso centroid height as a fraction of the box from its top (ours)
    centroid_radius: int = 2  # "centroid" averages a (2r+1)^2 neighbourhood (ours; 0 = the pixel)
    axis_width: int = 1  # "axis": columns either side of the central vertical axis (0 = one)
    # cv2.calcOpticalFlowFarneback arguments. The OpenCV tutorial's winsize 15 / levels 3 suit
    # textured scenes; inside a person's box the torso is often one flat colour, where a 15 px
    # window sees no gradient (aperture problem) and the centroid flow collapses: on the demo
    # scene (guide walking 1.8 px/frame, GT box) centroid flow was 0.18 px/frame at 15/3, 1.70 at
    # 31/4 and 1.81 at 51/5. We take 31/4: the window spans the torso's edges at coarse levels.
    pyr_scale: float = 0.5
    levels: int = 4
    winsize: int = 31
    # A speed option (ours): the ROI is shrunk to at most this many px tall before the
    # flow (vectors scaled back), so a close-up leader costs what a far one does. None = full size.
    max_height: int | None = None
    iterations: int = 3
    poly_n: int = 5
    poly_sigma: float = 1.2


@dataclass(frozen=True)
class MatchingParams:
    """Detection matching and accumulated differences (paper 3.2)."""

    #: "The minimum distance between coordinates is assumed to be the same detection in both
    #: frames" (3.2). We gate it: a match further than this many box heights is a new person.
    max_distance: float = 0.75
    #: Frames a person may go undetected and still be matched (the paper's "historical record of
    #: detections", 6.6, drawn purple). 0 = match only against the previous frame, as in 3.2.
    max_missed: int = 12
    #: "The Accumulate Differences stage applies a threshold filter which prevents outrageous
    #: values to sum up" (3.2): a per-frame change of width or height above this fraction of the
    #: box's size is not added to the cumulative sums.
    diff_threshold: float = 0.25
    #: Past boxes kept per person for drawing (purple) and for the role logics.
    history_length: int = 50
    #: Which person tracker gives the ids: ``"paper"`` (this nearest-box matcher, 3.2),
    #: ``"kalman"`` (:class:`TrackingParams`, ``groupleader.track.tracking``), or ``"auto"``: the
    #: paper's matcher for the paper's role logics (``paper``, ``exponential``), the Kalman
    #: tracker for ``ours``.
    kind: str = "auto"

    def __post_init__(self) -> None:
        check_ranges(self)
        if self.kind not in ("auto", "paper", "kalman"):
            raise ValueError(f"matching.kind must be auto, paper or kalman, got {self.kind!r}")


@dataclass(frozen=True)
class TrackingParams:
    """Person tracker of the ``ours`` pipeline (``groupleader.track.tracking``): a constant-velocity
    Kalman filter per person (Volkhardt, Weinrich and Gross 2013, "People tracking on a mobile
    companion robot"; Bewley et al. 2016, "Simple online and realtime tracking", SORT), Hungarian
    assignment gated by the filter's covariance (Wojke, Bewley and Paulus 2017, "Simple online
    and realtime tracking with a deep association metric", Deep SORT), low-score boxes that only
    keep tracks alive (Zhang et al. 2022, "ByteTrack: multi-object tracking by associating every
    detection box"), and hue-saturation histograms of the torso to re-identify a person after an
    occlusion (Algabri and Choi 2020, "Deep-learning-based indoor human following of mobile robot
    using color feature"). Scores are the HOG SVM margins of :class:`HOGParams` (not ByteTrack's
    0-1 confidences), so the score thresholds are ours, tuned with ``benchmarks/identity.py``.
    """

    #: Boxes scoring at least this are "high" (matched first, may start tracks); ByteTrack's
    #: track_thresh (0.5 of a 0-1 confidence). Tuned on HOG margins (0.1-4.7 on the real
    #: sequences, median 2.5): 0.0-0.5 score alike, 1.0 loses IDF1.
    high_score: float = 0.5
    #: Boxes below this are ignored; between it and ``high_score`` a box can only keep a
    #: confirmed track alive (ByteTrack's second association; ByteTrack drops below 0.1).
    low_score: float = 0.0
    #: A high box matching no track starts one only from this score (ByteTrack: det_thresh =
    #: track_thresh + 0.1). Tuned: 1.0 (0.3 and 1.5 alike within 1 IDF1 point, 1.0 fewest switches).
    new_score: float = 1.0
    #: Hits before a tentative track is confirmed and gets an id (SORT min_hits = 3; Deep SORT
    #: n_init = 3). A tentative track missing one frame is dropped (SORT, Deep SORT, ByteTrack).
    #: Tuned: 2 (IDF1 76 against 73 with 3 and 68 with 1: HOG misses people every few frames).
    n_init: int = 2
    #: Also return the boxes of tentative tracks, each with the id it keeps if confirmed (the
    #: paper's matcher returns every box; SORT and ByteTrack show confirmed tracks only).
    show_tentative: bool = False
    #: Frames a confirmed track may go unmatched and still be matched by its motion (ByteTrack's
    #: track_buffer = 30 frames; SORT's max_age = 1; Deep SORT's max_age = 70). 45 (ours): IDF1
    #: 69.7 -> 72.3 and ID switches 20 -> 21 on the four real sequences, the held-out two's mean
    #: over the upscale sweep 69.8 -> 71.1, role accuracy over the sweep unchanged
    #: (docs/notebook/2026-12-17-lab-notebook.md "Person tracker: how long a lost person is predicted").
    max_lost: int = 45
    #: Frames a lost person may stay away and still get their id back by appearance; after
    #: this they are forgotten and come back with a new id (ours; Deep SORT keeps 70 frames).
    reid_frames: int = 75
    #: Kalman process/measurement noise as fractions of the box height, per frame (Deep SORT's
    #: and ByteTrack's kalman_filter.py: 1/20 for position, 1/160 for velocity).
    std_position: float = 1.0 / 20.0
    std_velocity: float = 1.0 / 160.0
    #: Mahalanobis gate on the (cx, cy, aspect, h) innovation: the 0.95 quantile of chi-square
    #: with 4 degrees of freedom (Deep SORT's chi2inv95[4]).
    gate: float = 9.4877
    #: The gate's measurement noise on the height, as a multiple of ``std_position`` (ours):
    #: HOG's box of one person jumps by 20-30 % in height between frames (a partial body found at
    #: another pyramid level), and a box gated out of its person's track started a double of
    #: them. 2 (3 and 5 alike): IDF1 on the tuning sequences unchanged (74.0 over hog.upscale
    #: 1.48-1.50), on the two others +2.2 IDF1 and 3 switches fewer a point (measured in
    #: docs/notebook/2026-12-17-lab-notebook.md section "Person tracker: where identities switched").
    gate_height_noise: float = 2.0
    #: Observation-centric recovery (Cao et al. 2023, "Observation-centric SORT: rethinking SORT
    #: for robust multi-object tracking", OC-SORT: IoU 0.3): a person left unmatched is matched
    #: to a remaining box overlapping the box they were last seen with by at least this IoU, as
    #: the velocity estimated before an occlusion carries the prediction past where they stopped.
    #: 1.0 = off. 0.5: tuning sequences unchanged, 0.3 and 0.4 no better (ours: measured in
    #: docs/notebook/2026-12-17-lab-notebook.md section "Person tracker: where identities switched").
    recover_iou: float = 0.5
    #: No track is started from a box overlapping a box matched this frame, the prediction of a
    #: person lost at most ``max_lost`` frames, or a box starting a track this frame, by more
    #: than this IoU (ours): HOG often finds one body twice. 1.0 = off: at 0.5 it removed 2-7
    #: switches a sequence alone, but none left by ``gate_height_noise`` and ``recover_iou``
    #: (measured in docs/notebook/2026-12-17-lab-notebook.md section "Person tracker: where identities switched").
    birth_iou: float = 1.0
    #: Assignment cost = (1 - IoU) + centre_weight * centre distance / box height
    #: + appearance_weight * Bhattacharyya distance; pairs costing more than ``max_cost`` are not
    #: matched. ByteTrack matches on 1 - IoU below 0.8 (match_thresh); the centre term (ours)
    #: still ranks pairs whose boxes no longer overlap, e.g. after a few missed frames.
    centre_weight: float = 0.5
    #: 0: appearance only re-identifies. 0.3 (ours): on the tuning sequences over hog.upscale
    #: 1.48-1.50, 1.7 fewer switches and +0.5 IDF1 (0.2 and 0.4-0.5 no better; before the
    #: duplicate-track fixes 0.5 changed IDF1 by under half a point), measured in
    #: docs/notebook/2026-12-17-lab-notebook.md section "Person tracker: where identities switched". It also moves
    #: `ours` role accuracy with ``--fast`` (same section).
    appearance_weight: float = 0.3
    max_cost: float = 1.2
    #: IoU a low-score box needs with a confirmed track (ByteTrack's second association: 0.5).
    low_iou: float = 0.5
    #: IoU a tentative track needs with a high box (ByteTrack's unconfirmed tracks: 0.7 on
    #: 1 - IoU, i.e. IoU >= 0.3).
    tentative_iou: float = 0.3
    #: Appearance: hue x saturation bins of the torso's HS histogram (Algabri and Choi 2020 use
    #: an HS histogram; OpenCV's histogram-comparison tutorial uses 50 x 60 bins, too fine for
    #: torsos 15-40 px wide, so fewer).
    hue_bins: int = 16
    sat_bins: int = 8
    #: The torso as fractions of the detection box: rows top..bottom, columns left..right
    #: (ours; the HOG box is ``HOGParams.box_fraction`` of the window, head at the top).
    torso_rows: tuple[float, float] = (0.2, 0.6)
    torso_cols: tuple[float, float] = (0.25, 0.75)
    #: Pixels darker than this value (V of HSV, 0-255) have no reliable hue and are not counted
    #: (ours; CamShift's sample masks V < 32).
    min_value: int = 32
    #: Appearance memory: feature = momentum * feature + (1 - momentum) * new histogram
    #: (the exponential moving average of Wang et al. 2020, "Towards real-time multi-object
    #: tracking", JDE: 0.9). Only boxes overlapping no other box by more than ``clean_iou``
    #: update it, so a crossing person's colours do not leak into the other's.
    momentum: float = 0.9
    clean_iou: float = 0.1
    #: A person's memory takes a new box at most every this many frames (ours: a histogram
    #: costs about 0.1 ms a box, and clothes do not change within a fifth of a second).
    feature_every: int = 5
    #: Re-identification of a lost person: Bhattacharyya distance at most this (0 = identical)
    #: (ours; tuned: 0.5 re-identifies one more person than 0.35) and a centre in reach of where
    #: they could be (``PersonTracker._gap_distance``): within ``reid_radius`` of their box
    #: height plus ``reid_spread`` of the distance their own displacement per frame covers over
    #: the gap, of the segment from their last box to where that displacement carries it; no
    #: one once that carries their last box wholly out of the frame (they left the view). The
    #: reach is measured on the footage, so it is the same in pixels at any frame rate.
    reid_distance: float = 0.5
    reid_radius: float = 1.0
    #: 0.5 (ours, chosen before measuring): a walker's heading within about 30 degrees of the
    #: one they were last seen with (sin 30 deg = 0.5), or a walker slowing down. Replaces
    #: ``reid_speed`` (0.05 heights per frame in any direction: after the 68 frames a person
    #: who left rendered Zara01 was away, 4.4 heights, reaching someone entering elsewhere).
    reid_spread: float = 0.5

    def __post_init__(self) -> None:
        if self.n_init < 1 or self.max_lost < 0 or self.reid_frames < 0 or self.feature_every < 1:
            raise ValueError("tracking.n_init and tracking.feature_every must be >= 1, tracking.max_lost and "
                             "tracking.reid_frames >= 0")
        if self.hue_bins < 1 or self.sat_bins < 1:
            raise ValueError("tracking.hue_bins and tracking.sat_bins must be >= 1")
