"""The properties `python -m prove` establishes for one build, and which Frama-C run proves each.

A property is proven when every goal or assertion it names got the verdict Valid from its tool and
the supporting obligations it rests on are proven too. Runs (frama.py):
  eva_rte    Eva over set_gains, init, step, gains_default, valve_voltages on all inputs: 0 alarms
  eva_tanh   Eva over the single build's own tanh on every float: 0 alarms
  eva_order  Eva over classes of inputs that cover every state and input: the error order
  eva_valves Eva over classes of out->v that cover every float: valve_voltages' contract
  wp_fast    WP, Qed's let-free mode (fast), goals that need no rewriting by Qed
  wp_let     WP with Qed's let rewriting: the goals CVC4 needs it for
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Prop:
    """One property: id, contract item, what it says, the run and the goal/assertion names proving it."""
    id: str
    item: str
    text: str
    run: str
    names: tuple[str, ...]
    needs: tuple[str, ...] = field(default_factory=tuple)
    single_only: bool = False
    acsl: str = ""          # the ACSL name WP selects (-wp-prop) for a WP property

    @property
    def wp_name(self) -> str:
        return self.acsl or self.id


# Supporting obligations the contract's WP proofs rest on (the helpers' contracts in contract.c).
FRAMES = ("pam_ftc_all_finite", "pam_ftc_gains_valid", "pam_ftc_diagnose")
FRAMES_SINGLE = ("pam_ftc_tanhf", "pam_ftc_fabsf", "pam_ftc_sqrtf")
HELPERS = ("helper_frames", "helper_gains_valid", "helper_diagnose")

PROPS = (
    Prop("rte_api", "RTE", "set_gains, init, step, gains_default, valve_voltages: no run-time error for any "
         "argument contents or NULL pointer (Eva: 0 alarms)", "eva_rte", ("alarms",)),
    Prop("rte_tanh", "RTE", "the single build's tanh: no run-time error for any float (Eva: 0 alarms)",
         "eva_tanh", ("alarms",), single_only=True),
    Prop("helper_frames", "support", "the helpers WP takes at their contract write nothing outside their "
         "locals (Eva's output analysis over all inputs)", "eva_rte", ("frames",)),
    Prop("helper_gains_valid", "support", "pam_ftc_gains_valid returns non-zero iff every gain is finite "
         "and > 0", "wp_fast", ("typed_pam_ftc_gains_valid_",), ("helper_frames",), acsl="valid_iff"),
    Prop("helper_diagnose", "support", "pam_ftc_diagnose returns ERR_INPUT..ERR_RANGE", "wp_fast",
         ("typed_pam_ftc_diagnose_",), ("helper_frames",), acsl="diagnose_range"),
    Prop("a_rc_range", "(a)", "step returns one of PAM_FTC_OK..PAM_FTC_ERR_RANGE", "wp_fast",
         ("typed_prove_step_ensures_a_rc_range",), HELPERS),
    Prop("b_ok_s_estimates", "(b)", "rc == OK ==> out->s and every estimate in *st finite", "wp_let",
         ("typed_prove_step_ensures_b_ok_s_estimates",), HELPERS),
    Prop("b_ok_v", "(b)", "rc == OK ==> out->v finite", "wp_fast",
         ("typed_prove_step_ensures_b_ok_v",), HELPERS),
    Prop("c_err_state", "(c)", "rc != OK ==> every member of *st (estimates, k, ready) == its \\old value",
         "wp_let", ("typed_prove_step_ensures_c_err_state",), HELPERS),
    Prop("c_err_output", "(c)", "rc != OK ==> out->v == 0 && out->s == 0", "wp_fast",
         ("typed_prove_step_ensures_c_err_output",), HELPERS),
    Prop("d_null", "(d)", "a NULL pointer ==> ERR_ARG", "eva_order", ("d_null",)),
    Prop("d_not_ready", "(d)", "st->ready != PAM_FTC_READY ==> ERR_GAINS", "eva_order", ("d_not_ready",)),
    Prop("d_input", "(d)", "ready, an input not finite ==> ERR_INPUT", "eva_order", ("d_input",)),
    Prop("d_state", "(d)", "ready, inputs finite, an estimate not finite ==> ERR_STATE", "eva_order",
         ("d_state",)),
    Prop("e_invalid", "(e)", "set_gains: a gain not finite or <= 0 ==> ERR_GAINS and *st unchanged",
         "wp_fast", ("typed_prove_set_gains_invalid_gains_ensures_e_invalid",
                     "typed_prove_set_gains_complete_", "typed_prove_set_gains_disjoint_"), HELPERS),
    Prop("e_valid", "(e)", "set_gains: valid gains ==> OK, ready == PAM_FTC_READY, estimates unchanged",
         "wp_fast", ("typed_prove_set_gains_valid_gains_ensures_e_valid",), HELPERS),
    Prop("f_valves", "(f)", "valve_voltages: v finite ==> OK, u_l1 and u_l2 in [U_L_MIN, U_L_MAX]; v = 0 ==> both "
         "U0; v not finite ==> ERR_INPUT, a NULL pointer ==> ERR_ARG, nothing written", "eva_valves",
         ("f_valves_ok", "f_valves_zero", "f_valves_input", "f_valves_null")),
)

# What a property that tools here cannot prove would need (printed with its verdict).
WHY_NOT = {
    "b_ok_v": "on the fast path v = -(w18 + w33*tanh(w74)) is finite because IEEE rounding is monotone "
              "(v lies between its values at tanh = -1 and +1, which the sum test saw finite); no prover "
              "here proves that lemma: Z3 4.8.12 bit-blasting times out (> 120 s) on |fl(b*t)| <= |b| "
              "for |t| <= 1 alone, CVC4 1.8 (Debian's build has no floating-point theory) and Z3 with "
              "Why3's axiomatic floats time out; it needs Alt-Ergo >= 2.4 (FPA) or Colibri2 via Why3, "
              "or the lemma proven in Coq/Flocq and admitted",
    "rte_tanh": "Frama-C 25's Eva keeps NaN on the true side of a float comparison (NaN < 9.0625 enters "
                "the branch), so it flags the float-to-int conversion of kr, which NaN never reaches; WP "
                "with the provers here times out on the same goal; it needs a newer Frama-C (Eva) or an "
                "FPA prover",
}


def for_build(single: bool) -> list[Prop]:
    """The properties of one build (rte_tanh only where tanh is the build's own code)."""
    return [p for p in PROPS if single or not p.single_only]


def frames_for(single: bool) -> tuple[str, ...]:
    """The helpers whose 'assigns \\nothing' Eva's output analysis must confirm."""
    return FRAMES + (FRAMES_SINGLE if single else ())
