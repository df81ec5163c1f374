"""The rounds of the scan-efficient algorithm (:mod:`ilcrot.kinematic.scan_efficient`): scan,
identify, predict the table, correct what the model cannot explain, choose the next scans."""

from __future__ import annotations

import math
import time
from typing import TextIO

import numpy as np
from numpy.typing import NDArray

from ilcrot import _core
from ilcrot.hardware import check_tip
from ilcrot.kinematic.design import design_scans, field_scans
from ilcrot.kinematic.identify import Identification, identify, nominal, residual_structure
from ilcrot.kinematic.residual_field import field_scale, repeatability, residual_field
from ilcrot.kinematic.problem import KinematicProblem
from ilcrot.kinematic.safety import Decision, SafetyEnvelope, limit_step
from ilcrot.kinematic.scan_efficient import RoundReport, ScanEfficientConfig, ScanEfficientRun
from ilcrot.robot import Robot

__all__ = ["Rounds", "tip_distance_of"]

Array = NDArray[np.float64]

#: Degrees of freedom of repeated scans (a point scanned twice gives one) needed before the
#: model's lack of fit is judged and the run may stop.
REPEAT_DOF = 12


def tip_distance_of(robot: Robot) -> float:
    """The RCM-to-tip distance (mm) of a nominal IRISS model; ValueError for any other robot
    (the identified error model is the IRISS's)."""
    probe = np.array([[0.0, math.pi / 3, 0.0, 0.0], [0.3, 0.8, 1.5, 1.0], [-0.2, 1.2, -0.7, 2.0]])
    dist = float(np.linalg.norm(robot.tip(probe[0])))
    if not (math.isfinite(dist) and dist > 0) or not np.allclose(
        Robot.iriss(tip_distance_mm=dist).tip(probe), robot.tip(probe), atol=1e-9, rtol=0.0
    ):
        raise ValueError("problem.robot: the scan-efficient algorithm identifies the IRISS error model; "
                         "expected the nominal Robot.iriss(tip_distance_mm=...)")
    return dist


class Rounds:
    """State of one scan-efficient run (see :func:`ilcrot.kinematic.scan_efficient.run_scan_efficient`)."""

    def __init__(self, problem: KinematicProblem, cfg: ScanEfficientConfig, env: SafetyEnvelope, progress: TextIO | None) -> None:
        self.p, self.cfg, self.env, self.progress = problem, cfg, env, progress
        self.nd, self.nr = problem.grid.shape
        self.m = self.nd * self.nr
        q_nom = problem.grid.joints(problem.home)
        env.check_table(q_nom)
        self.tip_distance = tip_distance_of(problem.robot)
        self.q_ref = np.repeat(q_nom[:, :1], self.nr, axis=1).reshape(-1, 4)
        self.is_ref = np.arange(self.m) % self.nr == 0
        self.q = q_nom.reshape(-1, 4).copy()
        self.tables: list[Array] = [self.q.copy()]
        self.table_tips: list[Array] = []
        self.scan_q: list[Array] = []
        self.scan_tip: list[Array] = []
        self.scan_point: list[int] = []
        self.scan_pose: list[int] = []  # scans of one pose share its first scan's index
        self.scan_time: list[float] = []
        self.calls = 0
        self.lost = 0
        self.moves = 0
        self.scans_spent = [0]
        self.pred = [math.nan]
        self.pred_sigma = [math.nan]
        self.reports: list[RoundReport] = []
        self.decisions: list[Decision] = []
        self.condition: list[Array] = []
        self.damping: list[Array] = []
        self.tip_step: list[Array] = []
        self.corr = np.zeros((self.m, 3))
        self.field_var = np.zeros(self.m)
        self.field_cov = np.zeros((3, self.m, self.m))
        self.floor_mm = np.zeros(3)
        self.repeat_noise_mm = np.zeros(3)
        self.repeat_dof = 0
        self.field_noise_mm = np.full(3, 1e-9)
        self.count = np.zeros(self.m, dtype=np.int64)
        self.point_std = np.full(self.m, np.inf)
        roll = np.asarray(problem.grid.roll_rad)
        depth = np.asarray(problem.grid.depth_mm)
        self.grid_at = np.column_stack([np.tile(roll, self.nd), np.repeat(depth, self.nr)])
        self.model: Identification = nominal(cfg.noise_um, tip_distance_mm=self.tip_distance, registration=cfg.registration,
                                             drift=cfg.drift, prior_scale=cfg.prior_scale)
        self.fitted = False
        self.finish_reason: str | None = None
        self.k = 0
        self.chosen = np.zeros(0, dtype=np.int64)
        self.repeats: list[int] = []
        self.t0 = time.perf_counter()
        self.budget = cfg.max_scans if cfg.max_scans is not None else self.m

    # -- scanning ---------------------------------------------------------------------------
    def _scan(self, points: NDArray[np.int64], repeats: list[int] | None = None) -> tuple[list[tuple[int, int]], int]:
        """Scan ``points`` at the current table and, for ``repeats`` (indices of earlier scans),
        the joints of those scans again (a re-approach of the same pose)."""
        sensor, cfg = self.p.sensor, self.cfg
        tips = np.full((self.m, 3), np.nan)
        done: list[tuple[int, int]] = []
        lost = 0
        move = getattr(sensor, "move", None)
        jobs = [(int(g), self.q[int(g)].copy(), -1) for g in points]
        jobs += [(self.scan_point[i], self.scan_q[i].copy(), self.scan_pose[i]) for i in (repeats or [])]
        for g, q, pose in sorted(jobs, key=lambda job: job[0]):  # raster order: short moves

            if cfg.approach_offset is not None and callable(move):
                move(q + np.asarray(cfg.approach_offset))
                self.moves += 1
            self.calls += 1
            try:
                tip = check_tip(sensor.measure(q.copy()))
            except ValueError:  # no trustworthy tip (ScanRejected, ToolNotFound): left for later
                lost += 1
                continue
            if pose < 0:  # a scan at the table (a repeat re-approaches an earlier scan's pose)
                tips[g] = tip
                pose = len(self.scan_q)
            self.scan_pose.append(pose)
            self.scan_time.append((self.calls - 1) / 100.0)  # the drift's unit: 100 scans
            self.scan_q.append(q)
            self.scan_tip.append(tip)
            self.scan_point.append(g)
            done.append(divmod(g, self.nr))
        self.table_tips.append(tips)
        self.lost += lost
        return done, lost

    def _times(self, n: int, start: int) -> Array:
        """When ``n`` scans from scan number ``start`` on would be taken (unit: 100 scans)."""
        return (start + np.arange(n, dtype=np.float64)) / 100.0

    # -- identification and prediction -----------------------------------------------------------
    def _identify(self) -> None:
        cfg = self.cfg
        q, tips = np.array(self.scan_q), np.array(self.scan_tip)
        self.model = identify(q, tips, time=np.array(self.scan_time) if cfg.drift else None, tip_distance_mm=self.tip_distance,
                              registration=cfg.registration, drift=cfg.drift, loss=cfg.loss, prior_scale=cfg.prior_scale,
                              start=self.model if self.fitted else None)
        self.fitted = True

    def _corrections(self) -> None:
        res = self.model.residuals_um * 1e-3
        pts = np.array(self.scan_point)
        self.count = np.bincount(pts, minlength=self.m)
        self.repeat_noise_mm, self.repeat_dof = repeatability(res, np.array(self.scan_pose))
        signal = np.zeros(3)
        noise = np.maximum(self.repeat_noise_mm, 1e-9)
        if self.cfg.correct:
            scale, field_noise, significant = field_scale(res, pts, self.grid_at)
            signal = np.where(significant, scale, 0.0)
            noise = np.maximum(field_noise, 1e-9)
        self.floor_mm = signal
        field = residual_field(res, pts, self.grid_at, noise, signal)
        self.field_noise_mm = noise
        ref = (np.arange(self.m) // self.nr) * self.nr
        self.corr = np.where(self.is_ref[:, None], 0.0, field.mean_mm[ref] - field.mean_mm)
        g = np.arange(self.m)
        c = field.cov_mm2
        var = (c[:, g, g] + c[:, ref, ref] - 2.0 * c[:, g, ref]).sum(axis=0)
        self.field_var = np.where(self.is_ref, 0.0, np.maximum(var, 0.0))
        self.field_cov = c

    def _predict(self, k: int) -> Array:
        robot = self.model.robot
        pts = np.flatnonzero(~self.is_ref)
        prev = self.q[pts]
        e = robot.tip(self.q_ref[pts]) + self.corr[pts] - robot.tip(prev)
        a = self.cfg
        up = _core.kinematic_update(robot._chain, np.ascontiguousarray(prev), np.ascontiguousarray(e), 1.0, central=False,
                                    condition_limit=a.condition_limit, damping=a.damping)
        jac = np.ascontiguousarray(np.asarray(robot.jacobian(prev))[:, :, :3])
        safe, scale, clipped = limit_step(prev, np.asarray(up.q), jac, self.env)
        for n in np.flatnonzero((scale < 1.0) | clipped):
            i, j = divmod(int(pts[n]), self.nr)
            what = "joint_limit" if clipped[n] else "trust_region"
            self.decisions.append(Decision(k, what, i, j, f"predicted step scaled by {scale[n]:.3g} into the envelope"))
        table = self.q.copy()
        table[pts] = safe
        full = np.zeros(self.m)
        full[pts] = np.asarray(up.condition)
        self.condition.append(full.reshape(self.nd, self.nr))
        damp = np.zeros(self.m)
        damp[pts] = np.asarray(up.damping)
        self.damping.append(damp.reshape(self.nd, self.nr))
        step = np.zeros(self.m)
        step[pts] = np.linalg.norm(np.einsum("mij,mj->mi", jac, (safe - prev)[:, :3]), axis=1)
        self.tip_step.append(step.reshape(self.nd, self.nr))
        return table

    def _uncertainty(self, table: Array) -> tuple[float, float, float]:
        pts = np.flatnonzero(~self.is_ref)
        cov, _ms, var, _w = self.model.core.table_uncertainty(np.ascontiguousarray(table[pts]), np.ascontiguousarray(self.q_ref[pts]))
        per = np.trace(np.asarray(cov), axis1=1, axis2=2) + self.field_var[pts]
        ms = float(per.mean())
        self.point_std = np.zeros(self.m)
        self.point_std[pts] = np.sqrt(per)
        rms = math.sqrt(ms)
        sigma = math.sqrt(max(var, 0.0)) / (2.0 * rms) if rms > 0 else 0.0
        return rms * 1e3, sigma * 1e3, float(self.point_std.max()) * 1e3

    # -- the rounds -------------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        """Whether the run has ended (its reason is ``finish_reason``): the same question
        :attr:`ilcrot.kinematic.workspace.KinematicWorkspace.finished` answers, so one loop
        ``while not ws.finished: ws.step()`` drives either algorithm."""
        return self.finish_reason is not None

    def step(self) -> bool:
        """One round: scan what was chosen (the first design in round 0), identify, predict
        the table, choose the next scans. Returns whether another round follows."""
        if self.finish_reason is not None:
            return False
        if self.k == 0 and not self.scan_q and self.chosen.size == 0:
            k0 = min(self.cfg.initial_scans, self.budget)
            self.chosen, _ = design_scans(self.model, self.q, k0, criterion="d_optimal", time=self._times(self.m, self.calls))
        done, lost = self._scan(self.chosen, self.repeats)
        if not self.scan_q:
            self.finish_reason = "no scan returned a tip; nothing to identify"
            self.table_tips.pop()  # the uncorrected table keeps no scans
            return False
        self._identify()
        self._corrections()
        table = self._predict(self.k)
        rms, sigma, worst = self._uncertainty(table)
        self.tables.append(table)
        self.q = table
        self.scans_spent.append(self.calls)
        self.pred.append(rms)
        self.pred_sigma.append(sigma)
        self._report(self.k, done, lost, rms, sigma, worst)
        self.k += 1
        self.finish_reason, self.chosen, self.repeats = self._next(self.k, rms, sigma)
        return self.finish_reason is None

    def run(self) -> None:
        """Every round, until the run finishes."""
        while self.step():
            pass

    def _report(self, k: int, done: list[tuple[int, int]], lost: int, rms: float, sigma: float, worst: float) -> None:
        noise = float(np.linalg.norm(self.model.noise_um))
        res = self.model.residuals_um
        pts = np.array(self.scan_point)
        roll = np.asarray(self.p.grid.roll_rad)[pts % self.nr]
        depth = np.asarray(self.p.grid.depth_mm)[pts // self.nr]
        structure = residual_structure(res, self.model.noise_um, roll, depth)
        rep = RoundReport(
            round=k, scans=len(done) + lost, scans_total=self.calls, points=tuple(done), lost=lost,
            predicted_rms_um=rms, predicted_rms_sigma_um=sigma, predicted_point_max_um=worst,
            noise_um=tuple(float(v) for v in self.model.noise_um),  # type: ignore[arg-type]
            residual_rms_um=float(np.sqrt((res**2).sum(axis=1).mean())), structured=structure.significant,
            corrected=tuple(divmod(int(g), self.nr) for g in np.flatnonzero(np.linalg.norm(self.corr, axis=1) > 1e-3 * 0.25 * noise)),
            floor_um=float(np.linalg.norm(self.floor_mm)) * 1e3,
            repeat_noise_um=tuple(float(v) * 1e3 for v in self.repeat_noise_mm),  # type: ignore[arg-type]
            unobservable=len(self.model.unobservable),
        )
        self.reports.append(rep)
        if self.progress is not None:
            print(f"scan-efficient ILC: round {k}: {rep.scans} scans ({rep.scans_total} in all), predicted table error "
                  f"{rms:.2f} +- {sigma:.2f} um, noise {np.round(self.model.noise_um, 2).tolist()} um, "
                  f"model floor {rep.floor_um:.2f} um, {len(rep.corrected)} points corrected", file=self.progress)

    def _next(self, k: int, rms: float, sigma: float) -> tuple[str | None, NDArray[np.int64], list[int]]:
        cfg = self.cfg
        none = np.zeros(0, dtype=np.int64)
        checked = self.repeat_dof >= REPEAT_DOF
        # One scan's error: the non-repeatable noise once repeats show it (the fit's residual
        # noise also holds what the model cannot explain).
        noise = float(np.linalg.norm(self.field_noise_mm if checked and self.cfg.correct else self.model.noise_um * 1e-3)) * 1e3
        # Measured against what one scan of a re-approached pose scatters by, where that is
        # less: the field's noise can be inflated by structure the model has not explained yet,
        # and a target or an uncertainty taken from it stops the run with that structure still
        # in the table.
        if checked:
            noise = min(noise, float(np.linalg.norm(self.repeat_noise_mm)) * 1e3)
        target = cfg.target_um if cfg.target_um is not None else 0.5 * noise
        if rms + 2.0 * sigma <= target and checked:
            return f"the predicted table error {rms:.2f} +- {sigma:.2f} um is below the target {target:.2f} um", none, []
        if k >= cfg.max_rounds:
            return f"max_rounds={cfg.max_rounds} reached", none, []
        left = self.budget - self.calls
        if left <= 0:
            return f"the budget of {self.budget} scans is spent", none, []
        n = min(cfg.scans_per_round, left)
        repeats: list[int] = []
        if not checked:
            # Re-approach poses scanned once, spread over the scans so far (not the worst
            # explained: choosing by the residual would bias the spread of the repeats).
            poses = np.bincount(np.array(self.scan_pose), minlength=len(self.scan_pose))
            once = [i for i in range(len(self.scan_pose)) if poses[self.scan_pose[i]] == 1]
            r = min(REPEAT_DOF - self.repeat_dof, max(n // 2, 1), len(once))
            repeats = [once[int(j)] for j in np.linspace(0, len(once) - 1, r).round().astype(int)] if r > 0 else []
        chosen: list[int] = []
        if self.floor_mm.any() and len(repeats) < n:  # where the floor's correction is least known
            taken = np.isin(np.arange(self.m), chosen)
            chosen += field_scans(self.field_cov, self.field_noise_mm, (n - len(repeats) + 1) // 2,
                                  available=~taken & ~self.is_ref).tolist()
        uncertain = self.point_std * 1e3 > cfg.uncertainty_fraction * noise
        avail = (uncertain | (self.is_ref & uncertain.any())) & ~np.isin(np.arange(self.m), chosen)
        rest = n - len(repeats) - len(chosen)
        if rest > 0 and avail.any():
            _, _, _, weight = self.model.core.table_uncertainty(np.ascontiguousarray(self.q[~self.is_ref]),
                                                                 np.ascontiguousarray(self.q_ref[~self.is_ref]))
            picked, _ = design_scans(self.model, self.q, rest, criterion=cfg.criterion, time=self._times(self.m, self.calls),
                                     available=avail, table_weight=weight if cfg.criterion == "table" else None)
            chosen += picked.tolist()
        if not chosen and not repeats:
            return "the prediction's uncertainty is below the noise at every point", none, []
        return None, np.asarray(chosen, dtype=np.int64), repeats

    # -- the result ---------------------------------------------------------------------------
    def result(self) -> ScanEfficientRun:
        """The run so far as a :class:`ScanEfficientRun`."""
        elapsed_s = time.perf_counter() - self.t0
        p, nd, nr = self.p, self.nd, self.nr
        n_tab = len(self.tables)
        q_hist = np.stack(self.tables).reshape(n_tab, nd, nr, 4)
        tips = np.full((n_tab, self.m, 3), np.nan)
        for k, t in enumerate(self.table_tips[:n_tab]):
            tips[k] = t
        reference = self.model.predict_mm(self.q_ref[:: nr]) if self.fitted else np.full((nd, 3), np.nan)
        errors = np.repeat(reference, nr, axis=0)[None] - tips
        errors = errors.reshape(n_tab, nd, nr, 3)
        errors[:, :, 0] = 0.0
        norms = np.linalg.norm(errors[:, :, 1:], axis=-1).reshape(n_tab, -1)
        rms = [float(np.sqrt(np.nanmean(n[np.isfinite(n)] ** 2))) * 1e3 if np.isfinite(n).any() else math.nan for n in norms]
        mx = [float(np.nanmax(n)) * 1e3 if np.isfinite(n).any() else math.nan for n in norms]
        true_rms = true_max = None
        if p.truth is not None:
            t_ref = np.asarray(p.truth.tip(self.q_ref[:: nr]))
            tt = np.asarray(p.truth.tip(q_hist[:, :, 1:].reshape(-1, 4))).reshape(n_tab, nd, nr - 1, 3)
            tn = np.linalg.norm(t_ref[None, :, None, :] - tt, axis=-1).reshape(n_tab, -1)
            true_rms = [float(np.sqrt(np.mean(v**2))) * 1e3 for v in tn]
            true_max = [float(v.max()) * 1e3 for v in tn]
        n_up = n_tab - 1
        stats = getattr(p.sensor, "stats", None)
        counts: dict[str, object] = stats.as_dict() if stats is not None and hasattr(stats, "as_dict") else {}
        run = ScanEfficientRun(
            grid=p.grid, q=q_hist, tips_mm=tips.reshape(n_tab, nd, nr, 3), errors_mm=errors, reference_mm=reference,
            rms_um=rms, max_um=mx, true_rms_um=true_rms, true_max_um=true_max,
            contraction=np.full((n_up, nd, nr), np.nan),
            condition=np.stack(self.condition[:n_up]) if n_up else np.zeros((0, nd, nr)),
            damping=np.stack(self.damping[:n_up]) if n_up else np.zeros((0, nd, nr)),
            convergence_violated=False, violations=[],
            scans=self.calls, sensor_stats=counts, moves=self.moves,
            noise_um=float(np.mean(self.model.noise_um)) if self.fitted else self.cfg.noise_um,
            elapsed_s=elapsed_s, safety=self.env, decisions=list(self.decisions), learning_gain=[1.0] * n_up,
            tip_step_mm=np.stack(self.tip_step[:n_up]) if n_up else np.zeros((0, nd, nr)),
            frozen=np.zeros((nd, nr - 1), dtype=bool),
            rounds=list(self.reports), scans_spent=list(self.scans_spent[:n_tab]), predicted_rms_um=list(self.pred[:n_tab]),
            predicted_rms_sigma_um=list(self.pred_sigma[:n_tab]), corrections_mm=self.corr.reshape(nd, nr, 3).copy(),
            identification=self.model if self.fitted else None, home=np.asarray(p.home, dtype=np.float64).copy(),
            finish_reason=self.finish_reason, lost=self.lost,
        )
        return run
