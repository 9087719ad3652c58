//! What the measured order of the explicit energy update says (the drift study, part 3).

use super::tables::opt_num;
use crate::report::fmt_num;

/// What the measured order of the explicit update says, against the expectation
/// (about 2) and the truncation analysis of the implemented formula (1).
pub(super) fn explicit_order_note(
    order: Option<f64>,
    all: &[f64],
    signs: &[f64],
    ratio: Option<f64>,
) -> String {
    let listed = all.iter().map(|p| fmt_num(*p)).collect::<Vec<_>>().join(", ");
    let Some(p) = order else {
        return "The explicit update's order could not be measured (round-off or failed runs).".to_owned();
    };
    let all_negative = !signs.is_empty() && signs.iter().all(|s| *s < 0.0);
    let signs_text = signs.iter().map(|s| fmt_num(*s)).collect::<Vec<_>>().join(", ");
    let mut t = format!(
        "Observed orders of the explicit update: {listed} (finest pair {}). The compatible \
         update stays at round-off at every dt.\n\n",
        fmt_num(p)
    );
    let near2 = (p - 2.0).abs() <= 0.3;
    let near1 = (p - 1.0).abs() <= 0.2;
    t.push_str(&format!(
        "**Expected order about 2 (issue; the solver documents `EnergyUpdate::Explicit` as \
         O(dt^2)): {}.** ",
        if near2 {
            "agrees".to_owned()
        } else {
            format!("does not agree, measured {}", fmt_num(p))
        }
    ));
    t.push_str(
        "Truncation analysis of the implemented formula: over one step the compatible update \
         (exact) books `(dt/4) [S^n : (L^n + L^(n+1/2)) + S^(n+1) : (L'^(n+1/2) + L^(n+1))]` \
         (`L'` with the operator at `x^(n+1)`), the explicit one `dt S^n : L^(n+1/2)`. With \
         `S^(n+1) = S^n + dt S' + O(dt^2)` the difference is `-(dt^2 / 2) S' : L + O(dt^3)` per \
         step, and it does not telescope: for an elastic material `S' : L ~ V eps_dot : C : \
         eps_dot >= 0`, so the explicit update removes energy at the rate \
         `(dt/2) sum_i V_i eps_dot_i : C : eps_dot_i`, a global error of first order in dt, \
         negative (dissipative). It uses the stress at the start of the step while the kick \
         pair applies the mean of the forces at both ends. An O(dt^2) explicit update needs the \
         mid-step stress power, e.g. `(dt/2) [S^n : L_(x^n)(v^(n+1/2)) + S^(n+1) : \
         L_(x^(n+1))(v^(n+1/2))]`. ",
    );
    t.push_str(&format!(
        "Measured against this analysis: order {} ({}); signed final energy change \
         `(E_end - E_0) / E_0` of the explicit runs {} ({}).",
        fmt_num(p),
        if near1 { "agrees" } else { "does not agree" },
        signs_text,
        if all_negative {
            "all negative, as predicted"
        } else {
            "not all negative"
        }
    ));
    t.push_str(&format!(
        " The column `predicted first-order term` evaluates the leading term along each explicit \
         run from the solver's states, `-(dt/2) sum_n sum_i (S_i^(n+1) - S_i^n) : \
         sym(L_i^n + L_i^(n+1)) / 2`, over `E_0` (the linear EOS does not depend on `u`, so the \
         explicit and compatible runs have the same motion and differ only in `u`); measured \
         change / predicted term at the finest dt: {}.",
        opt_num(ratio)
    ));
    t
}
