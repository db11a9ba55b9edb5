//! The closed loop as the integrator sees it ([`OdeSystem`]): the right-hand side with its
//! faults, the event functions and what each event does, the noise's redraws.

use super::*;

impl OdeSystem for ClosedLoop {
    fn dim(&self) -> usize {
        self.layout.len()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64], history: &History) {
        let r = match self.phases.take() {
            None => self.evaluate(t, y, dydt, history, &mut stages::Untimed),
            Some(mut times) => {
                let r = self.evaluate(t, y, dydt, history, &mut times);
                times.rhs_calls += 1;
                self.phases = Some(times);
                r
            }
        };
        if let Err(e) = r {
            // The integrator stops at a non-finite derivative and names the component; the
            // fault keeps the full message for the caller.
            let i = self.fault_component(&e);
            dydt[i] = f64::NAN;
            if self.fault.is_none() {
                self.fault = Some(e);
            }
        }
    }

    fn n_events(&self) -> usize {
        self.n_contact_events + self.plant.passive.n_limit_events()
    }

    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        let Some(mut times) = self.phases.take() else {
            self.event_values(y, g);
            return;
        };
        let start = Instant::now();
        self.event_values(y, g);
        times.events_s += start.elapsed().as_secs_f64();
        times.event_calls += 1;
        self.phases = Some(times);
    }

    fn event_direction(&self, index: usize) -> Direction {
        if index < self.n_contact_events {
            Direction::Falling
        } else {
            Direction::Both
        }
    }

    fn on_event(&mut self, _t: f64, y: &mut [f64], event: Event) -> EventAction {
        match event {
            Event::State(i) if i < self.n_contact_events => {
                self.events.contact += 1;
                let l = &self.layout;
                let (q, qd) = (&y[l.q.clone()], &y[l.qd.clone()]);
                if self.kinematics(q, qd, true).is_ok()
                    && let Some(params) = &self.plant.contact_params
                {
                    let c = i / EVENTS_PER_CONTACT;
                    let kin = self.plant.contact_kinematics(&self.data, c);
                    if self.contacts[c].transition(params, &kin, i % EVENTS_PER_CONTACT) {
                        self.events.contact_transitions += 1;
                    }
                }
            }
            Event::State(_) => self.events.joint_limit += 1,
            Event::Time => {
                self.events.noise += 1;
                if let Some(n) = self.noise.as_mut() {
                    n.index += 1;
                    n.draw(&mut self.noise_p);
                }
            }
        }
        EventAction::Continue
    }

    fn after_step(&mut self, _t: f64) -> StepAction {
        let Some(n) = self.noise.as_mut() else {
            return StepAction::Unchanged;
        };
        let NoiseRedraw::Steps { every, restart } = n.spec.redraw else {
            return StepAction::Unchanged;
        };
        n.steps += 1;
        if n.steps < every {
            return StepAction::Unchanged;
        }
        n.steps = 0;
        n.index += 1;
        n.draw(&mut self.noise_p);
        self.events.noise += 1;
        if restart {
            StepAction::Restart
        } else {
            StepAction::Continue
        }
    }

    fn next_time_event(&self, t: f64) -> Option<f64> {
        let n = self.noise.as_ref()?;
        let NoiseRedraw::Period(p) = n.spec.redraw else {
            return None;
        };
        // The next redraw after the current sample, strictly ahead of t.
        let mut next = (n.index + 1) as f64 * p;
        if next <= t {
            next = ((t / p).floor() + 1.0) * p;
        }
        Some(next)
    }

    fn state_name(&self, index: usize) -> Option<Cow<'_, str>> {
        self.layout.name(index).map(Cow::Owned)
    }
}
