# Writes lab5_trailer.toml and lab5_trailer_noslip.toml from the numbers of the Rust derivation:
#   cargo test --release -p xval-systems lab5_derivation -- --ignored --nocapture | grep '^RUN' > deriv.txt
#   python3 crates/systems/src/lab5_toml_gen.py deriv.txt crates/systems/src
import re, math, sys, os
lines = [l for l in open(sys.argv[1]) if l.startswith('RUN')]
D = {}
for l in lines:
    parts = l.split()
    kind, name = parts[1], parts[2]
    kv = {}
    for p in parts[3:]:
        k, v = p.split('=', 1)
        kv[k] = v
    D[(kind, name)] = kv
def vec(s): return [float(x) for x in s.split(',')]
def box(s): return [tuple(float(y) for y in x.split(':')) for x in s.split(',')]
def g(x): return f"{x:.4g}"
def up(x, k=2):
    # round up to k significant digits
    if x == 0: return 0.0
    e = math.floor(math.log10(abs(x))) - (k - 1)
    return math.ceil(x / 10**e) * 10**e
def fmtf(x):
    return repr(float(f"{x:.6g}"))

th2 = math.radians(2.0)
runs = []
for g_, ts, tn in [(0.8,10,10),(0.9,10,10),(1.0,10,10),(1.1,10,4.9),(1.2,10,2.6),(1.3,7,1.9)]:
    runs.append((f"code_g{round(g_*100):03d}", 'code', g_, (0.0,0.0,th2,0.0), ts, tn))
for g_, ts, tn in [(0.8,20,20),(0.9,20,20),(1.0,20,20),(1.1,20,6.3),(1.2,20,3.3),(1.3,20,2.3)]:
    runs.append((f"handout_g{round(g_*100):03d}", 'handout', g_, (0.0,0.0,th2,0.0), ts, tn))
runs.append(("run_a", 'handout', 0.9, (0.05,0.03,0.06,0.004), 8, 8))
runs.append(("run_b", 'code', 1.15, (-0.2,0.1,0.15,-0.015), 6, 6))

def pset(set_, gain, n=None):
    if set_ == 'handout':
        s = f'set = "handout"\nU = 22.5\nm = 818.1818181818181\nL = 2.1336\nab = 0.85\ngain = {gain}\nCt = 53518.84172757994\nf = 2.0\n'
    else:
        s = f'set = "code"\nU = 79.2\nm = 818.1818181818181\nL = 2.1336\nab = 0.85\ngain = {gain}\nCt = 53518.84172757994\nf = 1.0\n'
    if n is not None: s += f"N = {n}\n"
    return s

def source(name, set_, gain, x0, T, ns):
    if name.startswith('code_'):
        return f"spec gain-sweep runs: set code_default, IgGain = {gain} (setter 15399-15400), V0 = 0, r0 = 0, th0 = 2 deg (15420-15430, x Pi/180 15442-15444), delta_s0 = 0; maxt default 10 s (15409)"
    if name.startswith('handout_'):
        return f"spec gain-sweep runs: set handout, gain = {gain} (15285 Ig = [0.8..1.2] m a b; 1.3 from 15400), th0 = 2 deg as the code's default, V0 = r0 = delta_s0 = 0; 'around 20 seconds' (15287-15288)"
    return {"run_a": "spec table 'Additional runs': run_a (gentle), set handout, gain 0.9", "run_b": "spec table 'Additional runs': run_b (larger amplitude), set code_default, gain 1.15"}[name]

def horizon_note(name, T, Tspec, sigma_txt):
    return ""

# ---------------- slip ----------------
H = []
H.append("""# lab5_trailer (slip rear tire): parameters, runs, L1 sampling, tolerances and the gain sweeps
# (spec: lab5_trailer.md). State x = (V, r, th, delta_s) (15210; Mathematica unknowns 15461).
#
# Every number below comes from `cargo test --release -p xval-systems lab5_derivation -- --ignored
# --nocapture` (crates/systems/src/lab5_derivation.rs): the printed linear model (state_slip) and
# the project's exact model integrated in Rust (RK4, h = 2.5e-4 s, no MuJoCo), compared on the
# run's output grid (0.01 s), and their rates compared on a 7^4 grid over the sampling box.
#
# Eigenvalues of state_slip at straight towing (1/s), largest real part first:
#   handout: g 0.8 -0.167 +- 18.27i; 0.9 -0.062 +- 17.63i; 1.0 0 +- 17.09i; 1.1 +0.0323 +- 16.64i;
#            1.2 +0.0438 +- 16.26i; 1.3 +0.0407 +- 15.93i; 1.5 +0.0060; 2.0 -0.150 (stable again);
#            the other pair -3.42 +- 7.83i (g 0.8) .. -2.81 +- 7.15i (g 1.3).
#   code:    g 0.8 -0.148 +- 13.92i; 0.9 -0.067; 1.0 0 +- 12.48i; 1.1 +0.056; 1.2 +0.104;
#            1.3 +0.145 +- 11.00i; 2.0 +0.315; 3.0 +0.352; other pair about -2.0 +- 6.1i.
# Largest |lambda| 18.3 1/s: at h = 5e-4 s, |lambda| h = 9.1e-3.
#
# Horizons: the spec's (10 s code, 20 s handout); an unstable run is cut where the growth
# th0 e^(s t) of its largest real part s would take th past 0.1 rad (t = ln(0.1/0.0349)/s =
# 1.053/s), so that the linear stages stay where linearisation holds: only code_g130
# (s = 0.145, 7.26 s -> 7 s) is cut (the handout's s <= 0.044 gives 24 s > 20 s).
# The runs' th amplitudes (project, Rust): see each run's `sampling.why`.
""")
H.append("""
[units]
set = "handout: the handout's Matlab lines (14892-14903); code: the Mathematica panel's entries, converted by process (15437-15450)"
U = "m/s (handout, U=50*.45) / km/hr entered (code, control u)"
m = "kg"
L = "m"
ab = "- (a/b ratio: ab / abRatio)"
gain = "- (Ig = gain m a b)"
Ct = "N/rad"
f = "Hz (spring: k = m (2 pi f)^2; handout 2, 14902)"
N = "- (no-slip penalty factor; lab5_trailer_noslip only)"
""")
for (name, set_, gain, x0, ts, tn) in runs:
    H.append(f"\n[params.{name}]\n" + pset(set_, gain))

def tol_block(lines):
    return "\n".join(lines)

for (name, set_, gain, x0, ts, tn) in runs:
    d = D[('slip', name)]
    bx = box(d['box']); l1 = vec(d['l1']); l2 = vec(d['l2gap']); thmax = float(d['thmax'])
    comps = ['V','r','th','delta_s']
    xs = ", ".join(f"{c} = [{fmtf(a)}, {fmtf(b)}]" for c,(a,b) in zip(comps,bx))
    x0s = ", ".join(f"{c} = {v!r}" for c,v in zip(comps,x0))
    out = f"""
[runs.{name}]
params = "{name}"
source = "{source(name,set_,gain,x0,ts,tn)}"
x0 = {{ {x0s} }}
horizon = {float(ts)}
timestep = 5.0e-4
ladder = [1.0e-3, 5.0e-4, 2.5e-4]
output_dt = 0.01
[runs.{name}.sampling]
samples = 64
seed = 121
x = {{ {xs} }}
why = "The run's own range of the project's exact model (Rust, RK4; header), each component widened by 10 % of its span at both ends (max |th| = {thmax:.4g} rad)."
[runs.{name}.linearise]
x_op = {{ V = 0.0, r = 0.0, th = 0.0, delta_s = 0.0 }}
eps = 1.0e-6
tolerance = {{ value = 1.0e-5, why = \"\"\"Straight towing (x = 0), where every printed stage's Jacobian is the exact model's (module test
linearisations_agree_at_straight_towing; code.process on the handout set excepted). Engine:
mjd_transitionFD (centred, eps = 1e-6) through RK4 at h = 5e-4 s: RK4's one-step map misses
e^(lambda h) by (lambda h)^5/120 <= 5e-13 (|lambda| h <= 9.1e-3); the differences' rounding
1e-16/eps = 1e-10 in A_d gives 1e-10/h = 2e-7 1/s in lambda_c, 3e-8 of the smallest |lambda|
(7.5 1/s). Rounded up to 1e-5.\"\"\" }}
abs = {{ value = 1.0e-6, why = "The marginal pair of g = 1 (real part 0 in exact arithmetic): the engine's rounding 2e-7 1/s (above), x 5." }}
"""
    H.append(out)

H.append("""
# System-wide sampling box (run_a's; every run sets its own).
[sampling]
samples = 64
seed = 121
""" + "x = { " + ", ".join(f"{c} = [{fmtf(a)}, {fmtf(b)}]" for c,(a,b) in zip(['V','r','th','delta_s'], box(D[('slip','run_a')]['box']))) + " }\n" + """why = "run_a's box (each run gives its own)."

# The project's exact model against the engine (same dynamics), on every run. The printed stages
# are declared approximations (module lab5_trailer) and judged by the amplitude ladder
# (xval::checks::amplitude) against these same floors, which is why no run carries tolerances
# measured from the gap between two printed models.
[tolerances]
l1_rel = { value = 1.0e-9, why = \"\"\"The project is the engine's model (module test project_is_the_engine_model): the residual is
rounding in MuJoCo's solve and in V' = -U c r - y' s r + y'' c - a r', which cancels terms of size
U |r| <= 22 x 4 against each other: ~1e-14 of the scale; 1e-9 leaves room, while a wrong term is
O(1) of a rate.\"\"\" }
l1_abs = { value = 1.0e-9, why = "Floor for a component whose engine value is near zero at every sample." }
l2_rel = { value = 1.0e-6, why = \"\"\"Same dynamics on both sides at the same h = 5e-4 s RK4 in different coordinates (the engine steps
(y, th, y', r), the stages (V, r, th, delta_s)): RK4's global error T |lambda| (|lambda| h)^4/120 with
|lambda| <= 18.3 1/s over T = 20 s is 2e-8 of the ranges; run_b's growth e^(0.081 x 6) = 1.6; 1e-6
covers the constants.\"\"\" }
l2_abs = { value = 1.0e-9, why = "Floor for a signal with a vanishing range." }
l3_min_order = { value = 3.5, why = "RK4's global error is O(h^4); over halving rungs the fitted slope lies within 0.5 of 4, a plateau gives about 0." }
l3_floor = { value = 1.0e-8, why = \"\"\"Rung errors below this are rounding (up to 8e4 steps x 1e-16 x the ranges' ratio), not an order
of h: no order is fitted. A stage with other dynamics has rung errors of O(1) of the ranges.\"\"\" }
l4_rel = { value = 1.0, why = "Not used: no run is conservative (the tire dissipates)." }
""")
# references: notes' claims for handout set, slip
REF = []
claims = {0.8: "stable (Ig < mab)", 0.9: "stable (Ig < mab)", 1.0: "the switch (Ig = mab)", 1.1: "unstable (Ig > mab)", 1.2: "unstable (Ig > mab)"}
def refs(model):
    o = ""
    for g_, c in claims.items():
        run = f"handout_g{round(g_*100):03d}"
        o += f"""
[[reference]]
quantity = "growth rate of r, {model}, Ig = {g_} m a b (notes: {c})"
seed_lines = "15278-15307 (slip runs, captions IgGain 0.8..1.2, 'as Ig became larger than mab, then the trailer became unstable'), 15324-15337" 
printed = "{c}"
unit = "1/s"
run = "{run}"
measure = {{ kind = "peak_growth", signal = "r" }}
note = "The notes plot r(t) for these gains with the handout's parameters (15293); the suite's number is the slope of ln(peak |r|): positive grows, negative decays."
"""
    return o
H.append(refs("slip") .replace("15278-15307 (slip runs","15278-15307 (slip runs"))
H.append("""
[[reference]]
quantity = "spring displacement plot range, code defaults (IgGain 0.8, slip): tick labels -0.06 .. 0.04"
seed_lines = "15372-15381 (ticks '-0.06 -0.04 -0.02 0.00 0.02 0.04', title 'spring displacement (mm) vs. time'), 15496-15499 (Plot of delta[t], not x 1000)"
printed = 0.06
unit = "m (the code plots delta[t] in metres under a title in mm)"
run = "code_g080"
measure = { kind = "amplitude", signal = "delta_s" }
note = "The panel's axis spans -0.06 .. 0.04 (plus the part of a tick interval the frame adds): max |delta_s| reported beside it, not judged."
""")

def sweep(name, params, stage, timestep, claim_extra, engine_modes=None, block=("V","r","th","delta_s"), values=None):
    vals = values or [0.5, 0.8, 0.9, 0.95, 1.05, 1.1, 1.2, 1.3, 1.4, 1.6, 2.0, 3.0]
    xop = ", ".join(f"{c} = 0.0" for c in block)
    em = f'engine_modes = "{engine_modes}"\n' if engine_modes else ""
    return f"""
[sweeps.{name}]
params = "{params}"
param = "gain"
unit = "Ig / (m a b)"
values = {vals}
stage = "{stage}"
{em}x_op = {{ {xop} }}
block = {list(block)!r}
eps = 1.0e-6
timestep = {timestep}
bisect_tol = 1.0e-6
printed = {{ value = 1.0, source = "14887-14890 (class: no side slip, stability required I < mab), 15278-15281, 15324-15326, 15336-15337 (unstable when Ig > mab)", tolerance = {{ value = 0.1, why = "The notes' claim is read off runs 0.1 apart in gain (15285): their plots place a switch between adjacent runs at best." }} }}
claim = "{claim_extra}"
why = \"\"\"Ig = gain m a b swept across the printed Ig = m a b (gain 1; 1.0 itself left out, where the
largest real part is 0 to rounding), to 3 m a b to see whether the sign stays.\"\"\"
""".replace("block = ['", "block = [\"").replace("', '", "\", \"").replace("']", "\"]")

H.append(sweep("gain_handout_slip", "handout_g100", "state_slip", "5.0e-4", "Slip tire (15278-15281): 'the goal now is to find if the trailer will become unstable as well when Ig < mab and if it will become stable when Ig >= mab'; conclusion (15324-15326): 'the trailer will become unstable when Ig > mab'. Set handout."))
H.append(sweep("gain_code_slip", "code_g100", "state_slip", "5.0e-4", "As gain_handout_slip, with the Mathematica defaults (set code_default)."))
open(os.path.join(sys.argv[2], 'lab5_trailer.toml'), 'w').write("".join(H))

# ---------------- noslip ----------------
H = []
H.append("""# lab5_trailer_noslip (no side slip at the rear tire): parameters, runs, L1 sampling, tolerances,
# the penalty ladder and the gain sweeps (spec: lab5_trailer.md). State x = (r, th, delta_s)
# (15264-15272; Mathematica unknowns 15472); V = b r (15216) is not a state.
#
# Every number below comes from `cargo test --release -p xval-systems lab5_derivation -- --ignored
# --nocapture` (crates/systems/src/lab5_derivation.rs): the printed linear model (state_noslip),
# the project's exact constrained model and the penalty model (the engine's forces, Lagrange in
# (y, th, y', r), damper N Ct / U at the axle) integrated in Rust (RK4; no MuJoCo), compared on the
# run's output grid (0.01 s).
#
# Eigenvalues of state_noslip at straight towing (1/s):
#   handout: g 0.8 -0.391 +- 17.69i, -10.83; 0.9 -0.185; 1.0 0 +- 17.09i; 1.1 +0.167; 1.2 +0.318;
#            1.3 +0.455 +- 16.30i, -10.18.     code: g 0.8 -0.544 +- 13.07i, -11.03; 0.9 -0.249;
#            1.0 0 +- 12.48i; 1.1 +0.212; 1.2 +0.393; 1.3 +0.551 +- 11.73i, -9.53.
#   Routh-Hurwitz on s^3 + (m b U/J) s^2 + (L^2 k/J) s + L k U/J (J = Ig + m b^2): stable iff
#   m b L > J, i.e. Ig < m a b: the class result (14887-14890) holds for (1B)-(3B).
# The penalty (damper c = N Ct / U) adds a fast mode of rate about c/m_eff, m_eff = m Ig/(Ig + m b^2):
#   c/(N m_eff) = 7.18 (handout g 0.8) .. 3.75 (code g 1.3) 1/s; at N = 1000 the fast eigenvalue is
#   -7171 .. -3741 1/s, and h = 5e-5 s gives h lambda = -0.36 .. -0.19 (RK4's bound 2.785; 1e-4 on
#   the ladder: -0.72). Its distance to the constrained motion is O(1/N): relative to the ranges,
#   N = 10, 100, 1000, 10000 give (handout_g080) 8.10e-2, 7.73e-3, 7.69e-4, 7.68e-5 (order 1.00).
#
# Horizons: the spec's (10 s code, 20 s handout), an unstable run cut where th0 e^(s t) would pass
# 0.1 rad (t = 1.053/s): code g 1.1, 1.2, 1.3 -> 4.9, 2.6, 1.9 s; handout 6.3, 3.3, 2.3 s; run_b
# keeps the spec's 6 s (its th reaches 0.84 rad: the large-amplitude run, outside the linear
# stages' validity, judged against the penalty's tolerances only).
""")
H.append("""
[units]
set = "handout: the handout's Matlab lines (14892-14903); code: the Mathematica panel's entries, converted by process (15437-15450)"
U = "m/s (handout, U=50*.45) / km/hr entered (code, control u)"
m = "kg"
L = "m"
ab = "- (a/b ratio: ab / abRatio)"
gain = "- (Ig = gain m a b)"
Ct = "N/rad"
f = "Hz (spring: k = m (2 pi f)^2; handout 2, 14902)"
N = "- (no-slip penalty factor: the axle's lateral damper is N Ct / U)"
""")
for (name, set_, gain, x0, ts, tn) in runs:
    H.append(f"\n[params.{name}]\n" + pset(set_, gain, 1000.0))

def slope(xs, ys):
    lx = [math.log(1/x) for x in xs]; ly = [math.log(y) for y in ys]
    n = len(lx); mx = sum(lx)/n; my = sum(ly)/n
    return sum((a-mx)*(b-my) for a,b in zip(lx,ly)) / sum((a-mx)**2 for a in lx)

for (name, set_, gain, x0, ts, tn) in runs:
    d = D[('noslip', name)]
    bx = box(d['box']); l1 = vec(d['l1']); l1p = vec(d['l1pen']); l2 = vec(d['l2gap']); pen = vec(d['pen'])
    es_rel = float(d['eigshift_rel']); es_abs = float(d['eigshift_abs']); vl = float(d['vlat_max']); thmax = float(d['thmax'])
    comps = ['r','th','delta_s']
    xs = ", ".join(f"{c} = [{fmtf(a)}, {fmtf(b)}]" for c,(a,b) in zip(comps,bx))
    x0n = (x0[1], x0[2], x0[3])
    x0s = ", ".join(f"{c} = {v!r}" for c,v in zip(comps,x0n))
    lin = name != 'run_b'
    # The linear stages are judged by the amplitude ladder, not by the penalty ladder: the least
    # order is the penalty distances' own slope.
    g_lin = 0.0
    order_pred = slope([10,100,1000], [p + 1.5*g_lin for p in pen[:3]])
    min_order = math.floor((order_pred - 0.05) * 20) / 20
    out = f"""
[runs.{name}]
params = "{name}"
source = "{source(name,set_,gain,x0,ts,tn)}; no-slip branch (noslip == True): r0, th0, delta_s0 only, V0 = b r0 (15469-15472)"
x0 = {{ {x0s} }}
horizon = {float(tn)}
timestep = 5.0e-5
ladder = [1.0e-4, 5.0e-5, 2.5e-5]
output_dt = 0.01
[runs.{name}.sampling]
samples = 64
seed = 121
x = {{ {xs} }}
why = "The run's own range of the project's constrained model (Rust, RK4; header), each component widened by 10 % of its span at both ends (max |th| = {thmax:.4g} rad)."
settle = {{ value = 8.0e-3, why = \"\"\"160 steps at h = 5e-5 s: the penalty's fast mode (h lambda = -0.19 .. -0.36, RK4 amplification
0.83 .. 0.70 per step) decays to below 1e-12 of its size, after which the state is on the penalty
model's slow manifold.\"\"\" }}
[runs.{name}.penalty]
params = ["N"]
values = [10.0, 100.0, 1000.0]
timesteps = [5.0e-4, 5.0e-4, 5.0e-5]
min_order = {{ value = {min_order}, why = \"\"\"The Rust penalty model's distance to the constrained one (header) is {pen[0]:.3e}, {pen[1]:.3e}, {pen[2]:.3e}
at N = 10, 100, 1000 (order 1 in 1/N: {slope([10,100,1000],pen[:3]):.3f}). The least order is that slope, less 0.05 for RK4's error on the initial layer, rounded down to 0.05 (the linear stages are judged by the amplitude ladder instead). A stage with other dynamics plateaus (order about 0).\"\"\" }}
why = \"\"\"A decade apart (spec: N = 10, 100, 1000). Each rung's h keeps h x fast rate <= 0.36 (the fast rate grows as N:
37-72, 370-720, 3700-7200 1/s): 5e-4, 5e-4, 5e-5 s, and every rung's h divides the output interval. The
N = 1000 rung is the run's own model at its own timestep: the run's engine trajectory, reused.\"\"\"
[runs.{name}.linearise]
x_op = {{ r = 0.0, th = 0.0, delta_s = 0.0 }}
eps = 1.0e-6
tolerance = {{ value = {fmtf(up(1.25*es_rel))}, why = \"\"\"Straight towing. The engine's slow eigenvalues are the penalty model's: the Rust penalty model's
Jacobian at N = 1000 against state_noslip's differs by {es_rel:.4e} of |lambda| at most (header; matched one to one),
x 1.25, rounded up. mjd_transitionFD's rounding (1e-16/eps/h = 2e-6 1/s at h = 5e-5) and RK4's
one-step error ((|lambda| h)^5/120 on the fast mode, 6e-5 of it; the slow ones 1e-17) add less.\"\"\" }}
abs = {{ value = {fmtf(up(1.25*es_abs))}, why = "The penalty's absolute shift of the slow eigenvalues at N = 1000, {es_abs:.4e} 1/s (header), x 1.25: a marginal pair (g = 1, real part 0 in the constrained model) within it counts as zero." }}
[runs.{name}.tolerances]
"""
    l1abs = up(1.25 * max(l1p)); l2rel = up(1.5 * pen[2])
    out += f"""l1_abs = {{ value = {fmtf(l1abs)}, why = "The penalty's rates at the settled states against the constrained ones over the box (header), {max(l1p):.4e}, x 1.25, rounded up. The linear stages are judged by the amplitude ladder (their defect here {max(l1):.3e}, at th up to {thmax:.4g} rad)." }}
l2_rel = {{ value = {fmtf(l2rel)}, why = "The penalty's distance at N = 1000 relative to the ranges, {pen[2]:.4e} (header), x 1.5, rounded up." }}
l3_floor = {{ value = {fmtf(l2rel)}, why = "The penalty gap, as l2_rel: every rung sits at it." }}
"""
    out += f"""violation = {{ value = {fmtf(up(1.25*vl))}, why = "The axle's lateral velocity v_lat: 0 at t = 0 (to_engine), O(1/N) on the slow manifold; the Rust penalty model's largest |v_lat| over the run at N = 1000, {vl:.4e} m/s, x 1.25, rounded up." }}
"""
    H.append(out)

H.append("""
# System-wide sampling box (run_a's; every run sets its own).
[sampling]
samples = 64
seed = 121
""" + "x = { " + ", ".join(f"{c} = [{fmtf(a)}, {fmtf(b)}]" for c,(a,b) in zip(['r','th','delta_s'], box(D[('noslip','run_a')]['box']))) + " }\n" + """why = "run_a's box (each run gives its own)."
settle = { value = 8.0e-3, why = "As the runs' (160 steps at 5e-5 s)." }

# Every run sets its own l1_abs, l2_rel, l3_floor and violation (the penalty's gaps, measured
# from the Rust penalty model against the constrained one); these are the fixed parts. The printed
# stages are declared approximations, judged by the amplitude ladder against the same floors.
[tolerances]
l1_rel = { value = 1.0e-9, why = "The runs' l1_abs (the penalty's, absolute) carries the judgement; this relative part is rounding." }
l1_abs = { value = 1.0e-2, why = "Replaced by every run's (the penalty's)." }
l2_rel = { value = 1.0e-3, why = "Replaced by every run's (the penalty's)." }
l2_abs = { value = 1.0e-9, why = "Floor for a signal with a vanishing range." }
l3_min_order = { value = 3.5, why = "RK4's global error is O(h^4); a plateau gives about 0 (not reached: every rung sits below the runs' l3_floor, the penalty gap)." }
l3_floor = { value = 1.0e-3, why = "Replaced by every run's (the penalty gap)." }
l4_rel = { value = 1.0, why = "Not used: no run is conservative (the penalty damper dissipates)." }
""")
H.append(refs("no slip").replace("15278-15307 (slip runs, captions IgGain 0.8..1.2, 'as Ig became larger than mab, then the trailer became unstable'), 15324-15337", "15308-15320 (no-slip runs, captions Gain=0.8..1.2, 'this condition will make the trailer unstable if Ig > mab'), 15328-15334"))
H.append(sweep("gain_handout_noslip", "handout_g100", "state_noslip", "5.0e-5", "No side slip: class result (14887-14890) 'stability required, I < mab'; 15308-15312: 'this condition will make the trailer unstable if Ig > mab'. Set handout, N = 1000 in the engine.", block=("r","th","delta_s")))
H.append(sweep("gain_code_noslip", "code_g100", "state_noslip", "5.0e-5", "As gain_handout_noslip, with the Mathematica defaults (set code_default).", block=("r","th","delta_s")))
H.append(sweep("gain_handout_noslip_15248", "handout_g100", "coupled.15248", "5.0e-5", "The printed intermediate r' Ig = -m b (V' + r U) - b k delta_s + k delta_s a (15248-15253), swept as printed; the engine's modes are picked by the project's eigenvalues (engine_modes), not by this stage's.", engine_modes="project", block=("r","th","delta_s")))
open(os.path.join(sys.argv[2], 'lab5_trailer_noslip.toml'), 'w').write("".join(H))
print("ok")
