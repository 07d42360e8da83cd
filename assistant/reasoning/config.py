"""Every threshold and weight of the reasoning core, in validated, frozen config objects.

One object per concern, bundled by :class:`ReasoningConfig`. Defaults are the paper's and the
reference code's constants (DESIGN.md §6, §8). The verifier has two named operating points:

* :meth:`VerifierConfig.robot_evaluation` — tau+ 0.35, tau- 0.45, tau_m 0.05, no score smoothing:
  the constants the reference code uses when the robot's re-verification is scored.
* :meth:`VerifierConfig.reference_live` — tau+ 0.35, tau- 0.35, tau_m 0.0 with an EMA of 0.55 on the
  scores: the reference code's live operating point.
* :meth:`VerifierConfig.live` — tau+ 0.35, tau- 0.45, tau_m 0.05 with an EMA of 0.8: the live
  assistant's operating point, tuned on simulated sessions (seeds 100-104) with
  ``inspect-assist evaluate live`` / ``replay trace``.

Choice (the paper is silent): "EMA 0.55" is read as xi = 0.55, the weight of the *past* in
``s̄_t = xi s̄_{t-1} + (1 - xi) s_t``, i.e. the same convention as Eq. conditional_rule. In the live
preset it smooths g+, g- (and the counterfactuals' g+) per claim before the threshold rule.

The posterior filter of Eq. conditional_rule (used by the verification evaluation) has no published
thresholds; the defaults theta_sup = theta_con = 0.5 and delta = 0.1 are this module's choice and the
evaluation re-selects them on inner folds anyway.
"""

from __future__ import annotations

from typing import Literal, Self

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "GateConfig",
    "HandlingConfig",
    "HysteresisConfig",
    "ProposalConfig",
    "ReasoningConfig",
    "ResponderConfig",
    "VerifierConfig",
]


class _Config(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class VerifierConfig(_Config):
    """Thresholds of the decision procedure (paper: Claim Verification, Visual Verification Protocol)."""

    tau_support: float = Field(default=0.35, ge=0.0, le=1.0)  # tau+
    tau_contradiction: float = Field(default=0.45, ge=0.0, le=1.0)  # tau-
    tau_margin: float = Field(default=0.05, ge=-1.0, le=1.0)  # tau^m: score separation and margin
    role_threshold: float = Field(default=0.65, gt=0.0, le=1.0)  # M_t(c,q) = clip(1 - e/0.65)
    epsilon: float = Field(default=1e-4, gt=0.0, lt=0.1)  # epsilon_D of Eq. decidability
    score_ema: float = Field(default=0.0, ge=0.0, lt=1.0)  # xi on (g+, g-); 0 = frame-wise
    # A clause that a KB counterfactual claim stands for (identity: the twin's claim) counts in g-
    # (True) or speaks against the claim only through the margin m_t (False; ``scoring.py``).
    counterfactual_clauses_refute: bool = True
    # Past-only posterior filter (Eq. conditional_rule).
    filter_xi: float = Field(default=0.55, ge=0.0, lt=1.0)
    theta_support: float = Field(default=0.5, ge=0.0, le=1.0)
    theta_contradiction: float = Field(default=0.5, ge=0.0, le=1.0)
    delta: float = Field(default=0.1, ge=0.0, le=1.0)

    @classmethod
    def robot_evaluation(cls, **overrides: float | bool) -> Self:
        """Reference operating point for scoring robot re-verification (DESIGN.md §8)."""
        return cls(**{"tau_support": 0.35, "tau_contradiction": 0.45, "tau_margin": 0.05} | overrides)

    @classmethod
    def reference_live(cls, **overrides: float | bool) -> Self:
        """The reference code's live point: 0.35 / 0.35 / margin 0.0 with EMA 0.55 (DESIGN.md §8)."""
        base = {"tau_support": 0.35, "tau_contradiction": 0.35, "tau_margin": 0.0, "score_ema": 0.55}
        return cls(**base | overrides)

    @classmethod
    def live(cls, **overrides: float | bool) -> Self:
        """Live assistant operating point, tuned on simulated sessions (seeds 100-104, ``evaluate
        live``): tau+ 0.30, tau- 0.45, tau_m 0.05. Against the reference live point tau- 0.45 and the
        margin removed every false support on the tuning seeds and cut proposal changes, at equal
        observable agreement (figures in the evaluation report). tau+ was 0.35 until the crops'
        state belief capped relation support (``roles.py``) and support was shown only after 6
        frames (``ReasoningConfig.live_with_slot_identity``); with those, 0.35 left gears boxed on
        their shafts at detector confidence 0.4-0.6 "can't tell" for whole sessions. Replayed on the
        recorded evidence of seeds 1000-1009 / 2000-2009 (tuning): agreement 0.842 / 0.742 at 0.35,
        0.844 / 0.753 at 0.30, 0.846 / 0.769 at 0.28, 0.846 / 0.774 at 0.25 - where a gear sitting
        high on its shaft was shown inserted (false support 0.020 in random_1002) and a false
        assertion followed; 0.30 keeps that margin (on 1800-1809 / 1900-1909, not tuned on: 0.807 /
        0.813 -> 0.836 / 0.838, no false support). With it tau- 0.35 made a false assertion on
        1800-1809 and 0.30 three on the tuning seeds, so tau- stays. EMA 0.5 (it was 0.8, which hid flicker that
        came from perception: a cover beside the housing read as seated, a look-alike on the table
        standing for the slot, a twin the detector cannot tell apart read as the right part; with
        those fixed where they arise, seeds 110-119 / 400-409: observable agreement 0.660 -> 0.685 /
        0.664 -> 0.678, latency p50 on 400-409 3.4 -> 2.5 s, no false support). A look-alike read in the claim's slot withholds
        support through the margin but does not contradict (``counterfactual_clauses_refute=False``):
        the detector's twin identity is too unreliable to send the operator back a step on it."""
        base = {"tau_support": 0.30, "tau_contradiction": 0.45, "tau_margin": 0.05, "score_ema": 0.5,
                "counterfactual_clauses_refute": False}  # fmt: skip
        return cls(**base | overrides)


class GateConfig(_Config):
    """Context gate g_eta: a linear softmax over the context vector (see ``gate.py``)."""

    learning_rate: float = Field(default=0.5, gt=0.0)
    epochs: int = Field(default=300, ge=1, le=100_000)
    l2: float = Field(default=1e-3, ge=0.0)  # pull towards the untrained default weights
    recency_s: float = Field(default=10.0, gt=0.0)  # time constant of the "time since change" feature


class ProposalConfig(_Config):
    """Step proposal (Eq. proposal_to_claim): expert scales, TopK and the retrieval index."""

    top_k: int = Field(default=2, ge=1)
    # Rules expert: ready (preconditions met) and open, evidence of the step's parts, already done.
    rules_ready: float = 3.0
    rules_evidence: float = 1.0
    rules_done: float = 2.0
    retrieval_scale: float = Field(default=4.0, ge=0.0)
    continuity_bonus: float = Field(default=2.0, ge=0.0)
    procedural_bonus: float = Field(default=3.0, ge=0.0)
    index_capacity: int = Field(default=64, ge=1)  # stored embeddings per step (oldest dropped)


class ResponderConfig(_Config):
    """Wording thresholds: when the responder may name a part, how many missing cues it lists."""

    identity_confidence: float = Field(default=0.5, ge=0.0, le=1.0)
    identity_margin: float = Field(default=0.2, ge=0.0, le=1.0)
    missing_role_min_weight: float = Field(default=0.3, ge=0.0, le=1.0)
    max_missing_roles: int = Field(default=2, ge=1)


class HandlingConfig(_Config):
    """When a part counts as in the operator's hand (``handling.HeldParts``): lifted - seen on
    ``rest_frames`` frames from ``min_confidence``, then not seen for ``lost_frames`` while other
    parts stay in view, its last box ``border`` of the image clear of the edge; held for ``hold_s``
    unless its family is seen again within ``back_within`` box diagonals of where it lay. A part
    seen within ``out_of_sight_s`` and not since is *out of sight*, the answer's fallback when no
    lift was seen."""

    min_confidence: float = Field(default=0.3, ge=0.0, le=1.0)
    rest_frames: int = Field(default=5, ge=1)
    lost_frames: int = Field(default=3, ge=1)
    border: float = Field(default=0.03, ge=0.0, lt=0.5)
    hold_s: float = Field(default=8.0, ge=0.0)
    back_within: float = Field(default=0.5, gt=0.0)
    # a part of the step at hand seen at most this long ago and not since is taken as the one in
    # hand when no lift was seen (``HeldParts.out_of_sight``; 0: off)
    out_of_sight_s: float = Field(default=4.0, ge=0.0)


class HysteresisConfig(_Config):
    """Frames a newly decided state must hold before it is shown (``temporal.StateDebouncer``,
    ``temporal.StepHysteresis``); 1 everywhere means no hysteresis. A new proposed step must also
    lead for ``step_dwell_s`` seconds (0: frames only)."""

    support_frames: int = Field(default=1, ge=1)
    contradiction_frames: int = Field(default=1, ge=1)
    insufficient_frames: int = Field(default=1, ge=1)
    step_frames: int = Field(default=1, ge=1)
    step_dwell_s: float = Field(default=0.0, ge=0.0, le=30.0)
    # ``memory_in_view``: frames every cue must read hidden before verified work is shown
    # insufficient, and read in view before it is shown supported again (``temporal.SwitchHysteresis``)
    hidden_frames: int = Field(default=1, ge=1)
    visible_frames: int = Field(default=1, ge=1)


class ReasoningConfig(_Config):
    """Everything one :class:`~assistant.reasoning.engine.ReasoningEngine` needs."""

    verifier: VerifierConfig = Field(default_factory=VerifierConfig.live)
    proposal: ProposalConfig = Field(default_factory=ProposalConfig)
    gate: GateConfig = Field(default_factory=GateConfig)
    responder: ResponderConfig = Field(default_factory=ResponderConfig)
    hysteresis: HysteresisConfig = Field(default_factory=HysteresisConfig)
    handling: HandlingConfig = Field(default_factory=HandlingConfig)
    # Verify every step claim on every frame (True) or only the proposal's active claims (False).
    verify_all_claims: bool = False
    # With verify_all_claims, what the operator is shown (``ReasoningEngine.shown_state``):
    # "visual" the current debounced verdict; "memory" the memory state (work once verified stays
    # shown as done); "memory_in_view" the memory state, except a supported claim whose every role
    # cue is hidden (e_tq < hidden_role_score for all its roles) is shown insufficient (a missing
    # part is evidence, a hidden one is not: contradictions stay shown).
    shown: Literal["visual", "memory", "memory_in_view"] = "visual"
    hidden_role_score: float = Field(default=0.2, ge=0.0, le=1.0)
    # A claim the operator confirmed that the verifier has not agreed with yet: done in memory (the
    # step moves on, nothing asks again) and shown "label" supported, or "seen" as the frame shows
    # it - supported once the debounced verdict is, insufficient before (the glasses say "done, not
    # in view"; ``ClaimStateEvent.held``). A correction stays shown contradicted either way, and a
    # robot's result is shown as it came (the robot's camera saw it).
    confirmed_shown: Literal["label", "seen"] = "label"
    # A visual contradiction of verified work counts only from this many frames in a row (1: at once;
    # ``assistant.reasoning.holdback``)
    regression_frames: int = Field(default=1, ge=1)
    # Warn about a contradicted claim once until it is supported or labelled, or its part is put in
    # its slot again (no nagging when a released contradiction is seen again).
    warn_once: bool = False
    # ... and not again within this long of the last warning about it (in the simulated demo a cover
    # on the table, read on the housing for a moment 3.8 s after its warning, was warned about twice)
    rewarn_after_s: float = Field(default=5.0, ge=0.0)
    # A contradiction of a claim never supported whose slot is seen empty, its part nowhere on the
    # target, is work not done yet, not work done wrong: not warned about (and not counted as
    # warned, so the part put in wrong later is; ``SessionView.not_placed_yet``). A regression from
    # supported, a slot not seen and a part on the target outside its slot are warned as before.
    quiet_until_placed: bool = False
    # A visual contradiction falls back to insufficient when the claim is no longer decidable.
    release_contradictions: bool = False
    # A frame that observes none of a claim's roles (every e_tq = 0) may still decide it from the
    # smoothed scores of earlier frames (True) or leaves it insufficient (False).
    decide_unobserved: bool = True
    # A visual contradiction of a claim whose slot reads empty is held back (insufficient) while a
    # part of its family is in the operator's hand (``handling.HeldParts``): the hand that puts it in
    # hides it, and "it does not look like ..." while the operator does the step is noise. On in the
    # live point (replays with the crops on, seeds 700-709 / 1000-1009 / 1100-1109: observable
    # agreement 0.793 / 0.804 / 0.783 -> 0.795 / 0.808 / 0.785, false contradiction 0.0054 -> 0.0049
    # on 1100-1109, nothing else changed).
    hold_while_in_hand: bool = False
    # A visual contradiction of verified work (memory supported) whose slot reads empty is held back
    # (insufficient) while a box of its part, however faint, still sits on the target
    # (``handling.HeldParts.faint_on_target``): the slot's fill threshold leaves such a box out.
    hold_verified_in_slot: bool = False
    # Show a claim blocked by a contradicted prerequisite as contradicted (True) or insufficient.
    show_blocked_as_contradicted: bool = True
    # A live claim must stay insufficient this long before the operator is asked to confirm it.
    confirm_dwell_s: float = Field(default=2.0, ge=0.0)
    # Label confidence rho of a button press or an annotation (speech uses the intent's confidence).
    explicit_label_confidence: float = Field(default=1.0, gt=0.0, le=1.0)
    # A bare "yes" / "no" answers a confirmation request the operator heard at most this long before
    # beginning to speak, and a bare "no, that is wrong" retorts the response heard at most
    # reply_window_s before (DialogueMemory.open_question / last_heard_claim).
    # A response is heard only reaction_s before the operator began (nobody answers a sentence
    # within a second of its start).
    answer_window_s: float = Field(default=10.0, gt=0.0)
    reply_window_s: float = Field(default=3.0, gt=0.0)
    reaction_s: float = Field(default=1.0, ge=0.0)
    # a bare yes / no with nothing asked is about the part put in its slot at most this long before
    # the operator began (DialogueMemory.acted_claim, assistant/reasoning/arrivals.py)
    acted_window_s: float = Field(default=6.0, ge=0.0)

    @classmethod
    def live(cls) -> Self:
        """The live assistant: tuned verifier point, contradictions released when the claim is hidden
        again, one warning per contradiction episode, hysteresis of 3 frames on contradiction and on
        falling back to insufficient, 3 frames on support (8 until the perception fixes above), and a proposed step shown only after it
        led for 3 frames and 1.5 s; every step claim verified on every frame, so work that is visible
        settles whatever step is proposed, and the memory state shown except verified work whose
        every cue is hidden (shown insufficient, still done in memory) for 3 frames in a row, shown
        supported again on the first frame a cue is in view (per frame, a housing read near
        ``hidden_role_score`` switched several times a second: claim.state events a minute on the
        replays of 1000-1009 / 2000-2009 / 2100-2109 71 / 66 / 70 -> 48 / 49 / 48, 1800-1809 /
        1900-1909 60 / 63 -> 43 / 50; agreement +0.002 / +0.002 / +0.003 / -0.004 / -0.002; 3 frames
        both ways: 45 a minute, agreement -0.002 to -0.004; 5 frames to hide: 43, agreement -0.002 to
        0.000 on the first three); a frame that observes none
        of a claim's roles leaves it insufficient whatever the smoothed scores carry; an empty slot
        does not contradict a claim while its part is in hand, nor verified work while a faint box
        of its part still sits on the target (random_2300 of the simulated cell: the inserted large
        gear read at 0.18, its look-alike on the table at 0.89, and the operator heard "it does not
        look like the large gear is fully inserted"; replayed, that false assertion goes and
        nothing changes on 1000-1009, 1800-1809, 1900-1909, 2000-2009, 2100-2109 or 2200-2209); a
        confirmation the frame does not show yet is shown insufficient, done in memory (agreement on
        the replays of 1000 / 2000 / 2100 0.846 / 0.755 / 0.844 -> 0.845 / 0.788 / 0.852, not tuned
        on 1800 / 1900 / 2200 0.832 / 0.836 / 0.826 -> 0.864 / 0.849 / 0.838, nothing else changed;
        corrections shown the same way: 0.822 / 0.794 / 0.780, kept shown; on 2300 / 2400 / 2500,
        looked at before, 0.853 / 0.833 / 0.839 -> 0.849 / 0.823 / 0.852, on 2600 streamed fresh
        0.841 -> 0.825 with latency p50 1.6 -> 0.7 s); and verified work is
        contradicted only after 8 contradicting frames in a row (``holdback``: in random_2500 a
        hand hid the inserted small gear for 2.5 s and the operator heard it was not inserted;
        replayed, that false assertion goes, and nothing changes on the eight other sets).
        Tuned on seeds 100-104 with
        ``evaluate live --rescore`` (figures in the evaluation report)."""
        return cls(
            verifier=VerifierConfig.live(),
            release_contradictions=True,
            warn_once=True,
            quiet_until_placed=True,
            verify_all_claims=True,
            decide_unobserved=False,
            shown="memory_in_view",
            hold_while_in_hand=True,
            hold_verified_in_slot=True,
            confirmed_shown="seen",
            regression_frames=8,
            hysteresis=HysteresisConfig(
                support_frames=3,
                contradiction_frames=3,
                insufficient_frames=3,
                step_frames=3,
                step_dwell_s=1.5,
                hidden_frames=3,
                visible_frames=1,
            ),
        )

    @classmethod
    def live_with_slot_identity(cls) -> Self:
        """The live point for a service reading look-alikes from crops (``vision.slot_identity``):
        support is shown after 6 frames, not 3. With the crops a look-alike's identity is certain
        enough to support a claim, so a wrong twin misread for a moment in the slot did (random_503
        of the simulated cell: false support 0.155 for 3 s); held 6 frames, with identity kept along
        tracks (``TrackerConfig.identity_keep`` 0.8, set with it by ``assistant.vision``), it did
        not, on any of the replayed seed sets (README, slot identity)."""
        live = cls.live()
        return live.model_copy(
            update={"hysteresis": live.hysteresis.model_copy(update={"support_frames": 6})}
        )

    @classmethod
    def robot_evaluation(cls) -> Self:
        return cls(verifier=VerifierConfig.robot_evaluation())
