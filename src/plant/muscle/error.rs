//! [`MtuError`], the states at which an MTU cannot be evaluated.

/// An MTU that cannot be evaluated at the given state, or a quantity that does not exist there.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum MtuError {
    /// l_CE ≤ 0 (or NaN): the force laws are undefined.
    #[error("CE length {l_ce} m is not positive")]
    NonPositiveCeLength {
        /// The offending l_CE \[m\].
        l_ce: f64,
    },
    /// An input is NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// The activity lies outside [0, 1].
    #[error("activity {a} is outside [0, 1]")]
    ActivityOutOfRange {
        /// The offending activity.
        a: f64,
    },
    /// l_CE > l_MTU: the SEE would have a negative length.
    #[error("CE length {l_ce} m exceeds the MTU length {l_mtu} m")]
    CeLongerThanMtu {
        /// l_CE \[m\].
        l_ce: f64,
        /// l_MTU \[m\].
        l_mtu: f64,
    },
    /// The force equilibrium (4) has no root on the physical side of either branch.
    #[error(
        "no CE velocity satisfies the force equilibrium at l_CE = {l_ce} m, l_MTU = {l_mtu} m, \
         l̇_MTU = {l_mtu_dot} m/s, a = {a}"
    )]
    NoVelocityRoot {
        /// l_CE \[m\].
        l_ce: f64,
        /// l_MTU \[m\].
        l_mtu: f64,
        /// l̇_MTU [m/s].
        l_mtu_dot: f64,
        /// a [–].
        a: f64,
    },
    /// ∂l_SEE/∂l_CE (74) does not exist: the tendon is slack (∂F_SEE/∂l_SEE = 0).
    #[error("the tendon is slack (zero SEE stiffness): dl_SEE/dl_CE is unbounded")]
    SlackTendon,
    /// ∂F_SEE/∂l_SEE + ∂F_MTU/∂l_CE = 0: the quasi-static length split is singular.
    #[error("SEE and CE stiffnesses cancel: the quasi-static length split is singular")]
    SingularStiffness,
    /// The MTU is not longer than its tendon slack length, so no SEE force can hold the CE.
    #[error("MTU length {l_mtu} m is not longer than the tendon slack length {l_see0} m")]
    MtuShorterThanSlack {
        /// l_MTU \[m\].
        l_mtu: f64,
        /// l_SEE0 \[m\].
        l_see0: f64,
    },
    /// No l_CE in (0, l_MTU − l_SEE0] satisfies the static equilibrium.
    #[error("no static equilibrium for l_MTU = {l_mtu} m, γ = {gamma}")]
    NoStaticEquilibrium {
        /// l_MTU \[m\].
        l_mtu: f64,
        /// γ [–].
        gamma: f64,
    },
    /// A parameter is non-physical (see
    /// [`MuscleParameterSet::problems`](super::MuscleParameterSet::problems)).
    #[error("MTU parameter `{name}` is not physical")]
    InvalidParameter {
        /// The parameter's model-file name.
        name: &'static str,
    },
    /// The MTU is not longer than the CE length the l_SEE0 rule asks for (l_CEopt, or
    /// `fit_l_ce_rel` · l_CEopt), so the rule has no positive solution.
    #[error(
        "MTU length {l_mtu} m is not longer than the CE length of the l_SEE0 rule, {l_ce_opt} m"
    )]
    MtuShorterThanOptimalCe {
        /// l_MTU \[m\].
        l_mtu: f64,
        /// The rule's CE length (l_CEopt unless `fit_l_ce_rel` ≠ 1) \[m\].
        l_ce_opt: f64,
    },
}
