//! Taking segments into an arm's queue ([`Executor::submit`]): a segment is accepted only
//! when it continues what the arm will be doing (the next of its plan, or a new plan from
//! where the arm stands), and a replacement is queued behind the segment that holds its
//! switch time. [`super::server`] calls it with segments `check_segment` passed.

use cell_ipc::{ExecutorMode, SEGMENT_REPLACES_FLAG, TrajectorySegment};

use super::{Executor, Pause, Switch};
use crate::trajectory::{Problem, Rejection, SegmentStart, check_continuation};

impl Executor {
    /// Queues a segment that passed [`check_segment`](crate::trajectory::check_segment),
    /// when it continues what the arm will be doing. On rejection nothing changes and the
    /// segment comes back with the reason.
    pub fn submit(
        &mut self,
        segment: Box<TrajectorySegment>,
    ) -> Result<(), (Rejection, Box<TrajectorySegment>)> {
        let refuse = |problem, reason| Rejection {
            reason,
            waypoint: None,
            joint: None,
            problem,
        };
        // After a stop the arm holds until resume or reset; a segment queued then would
        // wait there unseen, so it is refused like one sent during the stop.
        let stopped = self.mode == ExecutorMode::Holding && self.pause == Pause::None;
        if self.mode == ExecutorMode::Fault || self.pause == Pause::Stop || stopped {
            let why = refuse(
                Problem::NotReady { mode: self.mode },
                cell_ipc::RejectReason::NotReady,
            );
            return Err((why, segment));
        }
        if self.queue.len() >= self.settings.queue_capacity {
            let why = refuse(
                Problem::QueueFull {
                    queued: self.queue.len() as u32,
                },
                cell_ipc::RejectReason::Capacity,
            );
            return Err((why, segment));
        }
        if segment.flags & SEGMENT_REPLACES_FLAG != 0 {
            return self.submit_replacement(segment);
        }
        if let Err(why) =
            check_continuation(&segment, &self.segment_start(), &self.settings.continuity)
        {
            return Err((why, segment));
        }
        let last = segment.segment_index + 1 == segment.segment_count;
        self.open_plan = if last {
            None
        } else {
            Some((segment.plan_id, segment.segment_index))
        };
        self.queue.push_back(segment);
        if self.pause == Pause::Underrun {
            // The late segment arrived: the clock ramps back up along the path, or starts
            // at full speed when the arm waits at a segment end that is at rest anyway.
            if self
                .active
                .as_ref()
                .is_some_and(|a| a.t >= a.end_s() && a.ends_at_rest())
            {
                self.time_scale = self.speed;
            }
            self.pause = Pause::None;
            self.target_scale = self.speed;
            self.underrun_waited_s = 0.0;
            self.mode = ExecutorMode::Executing;
        }
        Ok(())
    }

    /// A new plan's first segment that replaces the running plan from a time on its clock:
    /// accepted when that plan runs, the time is still ahead and already streamed, and the
    /// segment starts at the running motion's position and velocity there. The old
    /// plan's segments after that time are dropped; the replacement waits behind the one
    /// holding it.
    fn submit_replacement(
        &mut self,
        segment: Box<TrajectorySegment>,
    ) -> Result<(), (Rejection, Box<TrajectorySegment>)> {
        let (old, at_s) = (segment.replaces_plan_id, segment.replace_at_s);
        let refusal = |problem| Rejection {
            reason: cell_ipc::RejectReason::Replacement,
            waypoint: None,
            joint: None,
            problem,
        };
        let running = self.active.as_ref().map_or(0, |a| a.segment.plan_id);
        let Some(active) = self.active.as_ref().filter(|_| running == old) else {
            let why = refusal(Problem::ReplaceNotRunning {
                replaces: old,
                running,
            });
            return Err((why, segment));
        };
        if self.switch.is_some() {
            return Err((refusal(Problem::ReplacePending { plan: old }), segment));
        }
        let now_s = active.plan_t0 + active.t;
        if at_s <= now_s + self.settings.tick_s {
            return Err((refusal(Problem::ReplaceTooLate { at_s, now_s }), segment));
        }
        // The segment of the old plan that holds `at_s`: the active one (position 0) or
        // one queued behind it (position k + 1).
        let chain = std::iter::once(&active.segment).chain(self.queue.iter());
        let mut t0 = active.plan_t0;
        let mut previous: Option<u32> = None;
        let mut complete = false;
        let mut found = None;
        for (position, s) in chain.enumerate() {
            let follows = previous.is_none_or(|p| s.plan_id == old && s.segment_index == p + 1);
            if !follows {
                break;
            }
            let w = s.waypoints();
            let end = w[w.len() - 1].time_from_start_s;
            if at_s <= t0 + end {
                found = Some((position, s.segment_index, at_s - t0));
                break;
            }
            t0 += end;
            previous = Some(s.segment_index);
            complete = s.segment_index + 1 == s.segment_count;
        }
        let Some((position, index, local_s)) = found else {
            let why = refusal(Problem::ReplaceBeyondMotion {
                at_s,
                known_s: t0,
                plan_complete: complete,
            });
            return Err((why, segment));
        };
        let holder = if position == 0 {
            &active.segment
        } else {
            &self.queue[position - 1]
        };
        let (q, qd, _) = crate::trajectory::sample(holder.waypoints(), local_s);
        let there = SegmentStart {
            positions_rad: q,
            velocities_rad_s: qd,
            continues: None,
        };
        if let Err(why) = check_continuation(&segment, &there, &self.settings.continuity) {
            return Err((why, segment));
        }
        while self.queue.len() > position {
            if let Some(dropped) = self.queue.pop_back() {
                self.spent.push_back(dropped);
            }
        }
        self.switch = Some(Switch {
            plan: old,
            segment: index,
            at_s: local_s,
        });
        self.open_plan =
            (segment.segment_count > 1).then_some((segment.plan_id, segment.segment_index));
        self.queue.push_back(segment);
        Ok(())
    }
}
