//! The hand-over between a run and its live view: a bounded queue that the 10 Hz loop never waits on. The
//! [`Recorder`](crate::Recorder) pushes a copy of every message it writes; a viewer's server (rpl-live) pops
//! them on its own thread. When the queue is full the oldest message is dropped and counted: a slow viewer
//! loses messages, the run loses nothing and never waits.

use crate::Schema;
use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::Duration;

/// One message on its way to the live view: what the recording holds for it.
#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    pub topic: String,
    /// The JSON schema (None: raw bytes, [`crate::RAW_ENCODING`]).
    pub schema: Option<Schema>,
    pub log_time: u64,
    pub data: Vec<u8>,
}

/// The messages of a run kept for a viewer, by default: about ten seconds of a run's every topic (a control
/// period writes 20-40 messages).
pub const CAPACITY: usize = 4096;

/// The producer's and the consumer's handle of one queue (cheap to clone).
#[derive(Clone, Debug)]
pub struct Tap(Arc<Shared>);

#[derive(Debug)]
struct Shared {
    state: Mutex<State>,
    ready: Condvar,
    capacity: usize,
}

#[derive(Debug, Default)]
struct State {
    queue: VecDeque<Message>,
    pushed: u64,
    dropped: u64,
    closed: bool,
}

/// What [`Tap::pop`] found.
#[derive(Debug, PartialEq)]
pub enum Popped {
    Message(Message),
    /// Nothing arrived within the timeout.
    Empty,
    /// Closed by the producer and drained.
    Closed,
}

/// How many messages went through a queue and how many a full queue dropped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    pub pushed: u64,
    pub dropped: u64,
}

impl Tap {
    /// A queue of at most `capacity` messages (at least one).
    pub fn new(capacity: usize) -> Self {
        Tap(Arc::new(Shared {
            state: Mutex::new(State::default()),
            ready: Condvar::new(),
            capacity: capacity.max(1),
        }))
    }

    // A panic elsewhere while holding the lock leaves a queue of whole messages: keep using it.
    fn state(&self) -> MutexGuard<'_, State> {
        self.0.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Queues `m`, dropping the oldest message if the queue is full; never waits for the consumer. After
    /// [`Tap::close`] messages are dropped.
    pub fn push(&self, m: Message) {
        let mut s = self.state();
        s.pushed += 1;
        if s.closed {
            s.dropped += 1;
            return;
        }
        if s.queue.len() >= self.0.capacity {
            s.queue.pop_front();
            s.dropped += 1;
        }
        s.queue.push_back(m);
        drop(s);
        self.0.ready.notify_one();
    }

    /// The oldest queued message, waiting at most `timeout` for one.
    pub fn pop(&self, timeout: Duration) -> Popped {
        let s = self.state();
        let (mut s, _) = self
            .0
            .ready
            .wait_timeout_while(s, timeout, |s| s.queue.is_empty() && !s.closed)
            .unwrap_or_else(|e| e.into_inner());
        match s.queue.pop_front() {
            Some(m) => Popped::Message(m),
            None if s.closed => Popped::Closed,
            None => Popped::Empty,
        }
    }

    /// No more messages: the consumer drains what is queued, then sees [`Popped::Closed`].
    pub fn close(&self) {
        self.state().closed = true;
        self.0.ready.notify_all();
    }

    pub fn counts(&self) -> Counts {
        let s = self.state();
        Counts {
            pushed: s.pushed,
            dropped: s.dropped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(k: u64) -> Message {
        Message {
            topic: "/tick".into(),
            schema: None,
            log_time: k,
            data: vec![k as u8],
        }
    }

    #[test]
    fn a_full_queue_drops_the_oldest_and_counts_it() {
        let tap = Tap::new(3);
        for k in 0..5 {
            tap.push(m(k));
        }
        assert_eq!(tap.counts(), Counts { pushed: 5, dropped: 2 });
        let got: Vec<u64> = (0..3)
            .map(|_| match tap.pop(Duration::ZERO) {
                Popped::Message(m) => m.log_time,
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(got, [2, 3, 4]);
        assert_eq!(tap.pop(Duration::from_millis(1)), Popped::Empty);
        tap.close();
        assert_eq!(tap.pop(Duration::from_secs(60)), Popped::Closed);
    }

    #[test]
    fn a_closed_queue_is_drained_first() {
        let tap = Tap::new(8);
        tap.push(m(1));
        tap.close();
        tap.push(m(2));
        assert_eq!(tap.pop(Duration::ZERO), Popped::Message(m(1)));
        assert_eq!(tap.pop(Duration::ZERO), Popped::Closed);
        assert_eq!(tap.counts(), Counts { pushed: 2, dropped: 1 });
    }

    #[test]
    fn a_waiting_consumer_wakes_for_a_message() {
        let tap = Tap::new(8);
        let consumer = {
            let tap = tap.clone();
            std::thread::spawn(move || tap.pop(Duration::from_secs(60)))
        };
        tap.push(m(7));
        assert_eq!(consumer.join().unwrap(), Popped::Message(m(7)));
    }
}
