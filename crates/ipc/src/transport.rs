//! Typed iceoryx2 publish–subscribe ports for the messages of [`msg`](crate::msg).
//!
//! A [`Transport`] owns one iceoryx2 [`Node`]; it opens or creates the
//! services and creates every [`Publisher`] and [`Subscriber`] at start-up
//! (all allocation, shared-memory mapping and file-system work happens
//! there). The control loop then polls: [`Subscriber::latest`] drains what
//! arrived without blocking and returns only the newest valid message;
//! [`Publisher::publish`] never blocks and drops (and counts) a message it
//! cannot deliver. There is no event `Listener`: nothing waits.
//!
//! # Allocation in the loop
//!
//! [`Subscriber::latest`] allocates nothing after start-up while the set of
//! publishers is unchanged (when a publisher joins, iceoryx2 maps its data
//! segment on the next receive, which does allocate).
//! [`Publisher::publish`] performs exactly one small heap allocation per
//! message inside iceoryx2 0.10: every loaned sample gets its shared state in
//! a new `Arc` (`ChunkMutSharedState::new`), whatever the service variant.
//! `tests/transport_alloc.rs` pins both facts. A control loop that must not
//! allocate at all hands outgoing messages through an
//! `perimo_controller::rtqueue` to a non-real-time thread that owns the
//! [`Publisher`] (ports are `Send`); the robot command, whose latency
//! matters, may accept the one allocation (a thread-cache hit in glibc).
//!
//! # Service names
//!
//! Each message type has a service `{prefix}/{Message::SERVICE}`, e.g.
//! `perimo/coach/gesture` with the default prefix `perimo`. Parallel test
//! runs or several daemons on one machine use distinct prefixes such as
//! `perimo/<instance>`.
//!
//! # One publisher: who owns a robot
//!
//! The robot protocol's services ([`Message::SINGLE_PUBLISHER`]:
//! `{prefix}/robot/command` and `{prefix}/robot/state`) are opened, by
//! publishers and subscribers alike, with `max_publishers(1)`: iceoryx2
//! itself then refuses a second publisher, so one controller commands a
//! robot and one driver serves it. [`Transport::publisher`] turns that
//! refusal into [`TransportError::Owned`], naming the node (and pid) that
//! holds the slot. Two facts of iceoryx2 0.10 this relies on:
//!
//! - `max_publishers` is fixed when a service is created; opening it asks
//!   for *at least* that many (`DoesNotSupportRequestedAmountOfPublishers`
//!   if the service has fewer). A robot service that another tool created
//!   with more slots would therefore open fine and admit two publishers: it
//!   is refused ([`TransportError::NotSinglePublisher`]).
//! - A dead owner's slot is no lock-out: iceoryx2 removes dead nodes' ports
//!   when a node is created and when a service is opened
//!   (`cleanup_dead_nodes_on_creation`, `cleanup_dead_nodes_on_open`), and
//!   [`Transport::publisher`] cleans the service up once more and retries
//!   before it reports the slot as owned. A node counts as dead as soon as
//!   its process is gone (its monitoring token is a file lock).
//!
//! # Threads
//!
//! The ports use iceoryx2's `ipc_threadsafe` service variant: it shares the
//! very same shared-memory resources as the plain `ipc` variant (so it talks
//! to Python or C++ processes using `ipc`), but its ports are `Send`, so they
//! can be created on the main thread and moved into the real-time thread. Its
//! internal mutex is uncontended when one thread owns a port.
//!
//! # Dead processes
//!
//! iceoryx2 has no daemon; a process that dies (SIGKILL) leaves its node,
//! ports and shared memory behind until another process removes them.
//! iceoryx2 0.10 does so automatically when a node is created or a service
//! opened (`cleanup_dead_nodes_on_creation` / `cleanup_dead_nodes_on_open`
//! in its default config), and on demand with
//! `Node::try_cleanup_dead_nodes`, wrapped here as
//! [`Transport::cleanup_dead_nodes`]. A dead publisher never stalls a
//! subscriber: `receive` is non-blocking and simply finds no new samples.
//! What a dead publisher does hold is its slot in the service's
//! `max_publishers`, so a restarted publisher may be refused until the dead
//! one is cleaned up — call [`Transport::cleanup_dead_nodes`] from the
//! non-real-time side every second or so (it lists the node directory, so it
//! must not run in the control loop). Towards dead subscribers our
//! publishers use `BackpressureStrategy::DiscardData` on services with safe
//! overflow, so a subscriber that stopped reading never blocks `publish`.

use core::marker::PhantomData;

use iceoryx2::node::{Node, NodeBuilder, NodeState, NodeView};
use iceoryx2::port::backpressure_strategy::BackpressureStrategy;
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::{LoanError, SendError};
use iceoryx2::prelude::{CallbackProgression, NodeName, ServiceName, SignalHandlingMode};
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;

use crate::msg::{Message, RejectReason};

/// The iceoryx2 service variant of every port (see the module docs).
pub type IpcService = iceoryx2::service::ipc_threadsafe::Service;

/// Errors of the transport.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TransportError {
    /// A service name is not a valid iceoryx2 service name.
    #[error("invalid iceoryx2 service name {name:?}: {source}")]
    InvalidServiceName {
        /// The rejected name.
        name: String,
        /// iceoryx2's reason.
        #[source]
        source: iceoryx2::service::service_name::ServiceNameError,
    },
    /// A node name is not a valid iceoryx2 node name.
    #[error("invalid iceoryx2 node name {name:?}: {source}")]
    InvalidNodeName {
        /// The rejected name.
        name: String,
        /// iceoryx2's reason.
        #[source]
        source: iceoryx2::prelude::SemanticStringError,
    },
    /// The iceoryx2 node could not be created.
    #[error("cannot create iceoryx2 node {name:?}: {source}")]
    Node {
        /// The node name.
        name: String,
        /// iceoryx2's reason.
        #[source]
        source: iceoryx2::node::NodeCreationFailure,
    },
    /// The service could not be opened or created (for example it exists
    /// with a different payload type or smaller limits).
    #[error("cannot open or create service {service:?}: {source}")]
    Service {
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError,
    },
    /// The service takes one publisher and has one: another process owns
    /// it (a second controller for one robot, or a second driver).
    #[error("{service} already has its one publisher{}", owner_text(owner))]
    Owned {
        /// The service name.
        service: String,
        /// Who holds the slot, e.g. `node "perimo-daemon-4242" (pid 4242)`,
        /// if iceoryx2 could tell.
        owner: Option<String>,
    },
    /// A single-publisher service ([`Message::SINGLE_PUBLISHER`]) exists
    /// with more publisher slots (another tool created it): it cannot
    /// guarantee one owner, so it is not used.
    #[error(
        "{service} exists with {max_publishers} publisher slots, not 1 (created by another \
         tool or an older perimo): it cannot guarantee one owner; stop the processes using \
         it, or use another prefix"
    )]
    NotSinglePublisher {
        /// The service name.
        service: String,
        /// Its publisher slots.
        max_publishers: usize,
    },
    /// The publisher port could not be created.
    #[error("cannot create a publisher on {service:?}: {source}")]
    Publisher {
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: iceoryx2::port::publisher::PublisherCreateError,
    },
    /// The subscriber port could not be created.
    #[error("cannot create a subscriber on {service:?}: {source}")]
    Subscriber {
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        #[source]
        source: iceoryx2::port::subscriber::SubscriberCreateError,
    },
    /// No sample could be loaned: the message was dropped (and counted).
    #[error("message dropped, no sample could be loaned: {0}")]
    Loan(LoanError),
    /// The sample could not be delivered: the message was dropped (and
    /// counted).
    #[error("message dropped, delivery failed: {0}")]
    Send(SendError),
}

fn owner_text(owner: &Option<String>) -> String {
    owner
        .as_ref()
        .map(|o| format!(", held by {o}"))
        .unwrap_or_default()
}

/// Settings of a [`Transport`]; [`Default`] gives the production values.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TransportConfig {
    /// Prefix of every service name, without a trailing `/`; default
    /// `perimo`.
    pub prefix: String,
    /// Samples a subscriber buffers per publisher before the oldest is
    /// overwritten (safe overflow); default 4. Only the newest is used, so a
    /// small buffer loses nothing that matters.
    pub subscriber_buffer_size: usize,
    /// Samples a late-joining subscriber receives from the past; default 0.
    pub history_size: usize,
    /// Publishers per service; default 2 (iceoryx2's default). Not for the
    /// robot protocol's services, which always take one
    /// ([`Message::SINGLE_PUBLISHER`]).
    pub max_publishers: usize,
    /// Subscribers per service; default 8.
    pub max_subscribers: usize,
    /// Nodes per service; default 20.
    pub max_nodes: usize,
    /// Upper bound on samples [`Subscriber::latest`] takes per call, so one
    /// call has a bounded duration; default 256.
    pub max_drain: usize,
}

impl Default for TransportConfig {
    fn default() -> Self {
        Self {
            prefix: "perimo".to_owned(),
            subscriber_buffer_size: 4,
            history_size: 0,
            max_publishers: 2,
            max_subscribers: 8,
            max_nodes: 20,
            max_drain: 256,
        }
    }
}

impl TransportConfig {
    /// The default config with another service prefix, e.g.
    /// `perimo/test-1234`.
    #[must_use]
    pub fn with_prefix(prefix: impl Into<String>) -> Self {
        Self {
            prefix: prefix.into(),
            ..Self::default()
        }
    }

    /// The full service name of message type `T`: `{prefix}/{T::SERVICE}`.
    #[must_use]
    pub fn service_name<T: Message>(&self) -> String {
        format!("{}/{}", self.prefix.trim_end_matches('/'), T::SERVICE)
    }
}

/// Result of a dead-node cleanup pass.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DeadNodeCleanup {
    /// Dead nodes whose resources were removed.
    pub cleaned: u64,
    /// Dead nodes that could not be removed (permissions, or another process
    /// is removing them right now).
    pub failed: u64,
}

/// One iceoryx2 node and the factory for typed ports.
pub struct Transport {
    node: Node<IpcService>,
    config: TransportConfig,
}

impl core::fmt::Debug for Transport {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Transport")
            .field("node", self.node.name())
            .field("config", &self.config)
            .finish()
    }
}

impl Transport {
    /// Creates the iceoryx2 node `node_name`. iceoryx2 installs no signal
    /// handler (`SignalHandlingMode::Disabled`): the daemon handles signals
    /// itself.
    pub fn new(node_name: &str, config: TransportConfig) -> Result<Transport, TransportError> {
        let name = NodeName::new(node_name).map_err(|source| TransportError::InvalidNodeName {
            name: node_name.to_owned(),
            source,
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<IpcService>()
            .map_err(|source| TransportError::Node {
                name: node_name.to_owned(),
                source,
            })?;
        Ok(Transport { node, config })
    }

    /// The config this transport was created with.
    #[must_use]
    pub fn config(&self) -> &TransportConfig {
        &self.config
    }

    /// The full service name of message type `T`.
    #[must_use]
    pub fn service_name<T: Message>(&self) -> String {
        self.config.service_name::<T>()
    }

    fn open_service<T: Message>(
        &self,
    ) -> Result<(String, PortFactory<IpcService, T, ()>), TransportError> {
        let service = self.service_name::<T>();
        let name =
            ServiceName::new(&service).map_err(|source| TransportError::InvalidServiceName {
                name: service.clone(),
                source,
            })?;
        let c = &self.config;
        let max_publishers = if T::SINGLE_PUBLISHER {
            1
        } else {
            c.max_publishers.max(1)
        };
        let factory = self
            .node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(c.subscriber_buffer_size.max(1))
            .history_size(c.history_size)
            .max_publishers(max_publishers)
            .max_subscribers(c.max_subscribers.max(1))
            .max_nodes(c.max_nodes.max(1))
            .open_or_create()
            .map_err(|source| TransportError::Service {
                service: service.clone(),
                source,
            })?;
        // Opening asks for at least one slot: a service created with more
        // would admit a second owner.
        let slots = factory.static_config().max_publishers();
        if T::SINGLE_PUBLISHER && slots != 1 {
            return Err(TransportError::NotSinglePublisher {
                service,
                max_publishers: slots,
            });
        }
        Ok((service, factory))
    }

    /// Creates a publisher for `T` on `{prefix}/{T::SERVICE}`.
    ///
    /// When the service's publisher slots are taken, the dead nodes of the
    /// service are removed and the creation retried once: a process that
    /// died holding a slot does not keep it. A single-publisher service
    /// ([`Message::SINGLE_PUBLISHER`]) whose slot a live process holds gives
    /// [`TransportError::Owned`], naming that process.
    pub fn publisher<T: Message>(&self) -> Result<Publisher<T>, TransportError> {
        let (service, factory) = self.open_service::<T>()?;
        let create = || {
            factory
                .publisher_builder()
                .backpressure_strategy(BackpressureStrategy::DiscardData)
                .create()
        };
        let port = match create() {
            Err(PublisherCreateError::ExceedsMaxSupportedPublishers) => {
                let _ = factory.try_cleanup_dead_nodes();
                create()
            }
            other => other,
        };
        let port = match port {
            Ok(p) => p,
            Err(PublisherCreateError::ExceedsMaxSupportedPublishers) if T::SINGLE_PUBLISHER => {
                return Err(TransportError::Owned {
                    owner: publisher_owners(&factory),
                    service,
                });
            }
            Err(source) => {
                return Err(TransportError::Publisher {
                    service: service.clone(),
                    source,
                });
            }
        };
        Ok(Publisher {
            port,
            service,
            counters: PublisherCounters::default(),
        })
    }

    /// Creates a subscriber for `T` on `{prefix}/{T::SERVICE}` that accepts
    /// messages at most `max_age_ns` old (see [`Message::validate`]).
    pub fn subscriber<T: Message>(&self, max_age_ns: u64) -> Result<Subscriber<T>, TransportError> {
        let (service, factory) = self.open_service::<T>()?;
        let port = factory
            .subscriber_builder()
            .buffer_size(self.config.subscriber_buffer_size.max(1))
            .create()
            .map_err(|source| TransportError::Subscriber {
                service: service.clone(),
                source,
            })?;
        Ok(Subscriber {
            port,
            service,
            max_age_ns,
            max_drain: self.config.max_drain.max(1),
            counters: SubscriberCounters::default(),
            _msg: PhantomData,
        })
    }

    /// Removes the resources of every dead iceoryx2 node on this machine
    /// (processes that died without cleaning up), which also frees the
    /// publisher and subscriber slots they held. Non-blocking, but it lists
    /// and removes files: call it from the non-real-time side, e.g. once per
    /// second.
    pub fn cleanup_dead_nodes(&self) -> DeadNodeCleanup {
        let state = self.node.try_cleanup_dead_nodes();
        DeadNodeCleanup {
            cleaned: state.cleanups,
            failed: state.failed_cleanups,
        }
    }

    /// Number of nodes with this name that iceoryx2 currently sees as dead
    /// (their process is gone but their resources are not yet removed).
    pub fn dead_nodes_named(&self, node_name: &str) -> usize {
        let mut n = 0;
        let _ = Node::<IpcService>::list(self.node.config(), |state| {
            if let NodeState::Dead(view) = &state
                && view
                    .details()
                    .as_ref()
                    .is_some_and(|d| d.name().as_str() == node_name)
            {
                n += 1;
            }
            CallbackProgression::Continue
        });
        n
    }
}

/// The nodes of the publishers of a service, e.g. `node
/// "perimo-daemon-4242" (pid 4242)`; `None` if iceoryx2 cannot tell.
fn publisher_owners<T: Message>(factory: &PortFactory<IpcService, T, ()>) -> Option<String> {
    let mut ids = Vec::new();
    factory.dynamic_config().list_publishers(|d| {
        ids.push(d.node_id);
        CallbackProgression::Continue
    });
    let mut owners = Vec::new();
    let describe = |view: &dyn NodeView, state: &str| match view.details() {
        Some(d) => format!(
            "node {:?} (pid {}{state})",
            d.name().as_str(),
            d.process_id().value()
        ),
        None => format!("a node{state}"),
    };
    let _ = factory.nodes(|node| {
        match &node {
            NodeState::Alive(v) if ids.contains(v.id()) => owners.push(describe(v, "")),
            NodeState::Dead(v) if ids.contains(v.id()) => {
                owners.push(describe(v, ", dead, its port not yet removed"));
            }
            NodeState::Inaccessible(id) if ids.contains(id) => {
                owners.push("a node of another user".to_owned());
            }
            _ => {}
        }
        CallbackProgression::Continue
    });
    (!owners.is_empty()).then(|| owners.join(", "))
}

/// Counters of a [`Publisher`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PublisherCounters {
    /// Messages handed to iceoryx2 successfully.
    pub published: u64,
    /// Messages dropped because no sample could be loaned or sent.
    pub dropped: u64,
}

/// A typed, non-blocking publisher.
pub struct Publisher<T: Message> {
    port: iceoryx2::port::publisher::Publisher<IpcService, T, ()>,
    service: String,
    counters: PublisherCounters,
}

impl<T: Message> core::fmt::Debug for Publisher<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Publisher")
            .field("service", &self.service)
            .field("counters", &self.counters)
            .finish()
    }
}

impl<T: Message> Publisher<T> {
    /// Copies `msg` into a shared-memory sample and delivers it to every
    /// connected subscriber. Never blocks: a subscriber with a full buffer
    /// loses its oldest sample; if no sample can be loaned or delivery fails
    /// the message is dropped, counted in [`PublisherCounters::dropped`], and
    /// the error returned. iceoryx2 0.10 allocates once per call (see the
    /// module docs).
    pub fn publish(&mut self, msg: &T) -> Result<(), TransportError> {
        let sample = match self.port.loan_uninit() {
            Ok(s) => s,
            Err(e) => {
                self.counters.dropped += 1;
                return Err(TransportError::Loan(e));
            }
        };
        match sample.write_payload(*msg).send() {
            Ok(_) => {
                self.counters.published += 1;
                Ok(())
            }
            Err(e) => {
                self.counters.dropped += 1;
                Err(TransportError::Send(e))
            }
        }
    }

    /// The counters since creation.
    #[must_use]
    pub fn counters(&self) -> PublisherCounters {
        self.counters
    }

    /// The full service name.
    #[must_use]
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// Counters of a [`Subscriber`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SubscriberCounters {
    /// Samples taken from iceoryx2.
    pub received: u64,
    /// Samples that failed validation for any reason but age.
    pub rejected: u64,
    /// Samples older than the subscriber's `max_age_ns`.
    pub stale: u64,
    /// Valid samples superseded by a newer valid one in the same drain.
    pub superseded: u64,
    /// `receive` calls that failed (e.g. a connection to a new publisher
    /// could not be established); the drain stops at such an error.
    pub receive_errors: u64,
    /// Invalid samples by reason, indexed by [`RejectReason::index`]
    /// (stale ones included under [`RejectReason::Stale`]).
    pub by_reason: [u64; RejectReason::COUNT],
}

impl SubscriberCounters {
    /// The count of samples rejected for `reason`.
    #[must_use]
    pub fn rejected_for(&self, reason: RejectReason) -> u64 {
        self.by_reason[reason.index()]
    }
}

/// A typed, polling subscriber that keeps only the newest valid message.
pub struct Subscriber<T: Message> {
    port: iceoryx2::port::subscriber::Subscriber<IpcService, T, ()>,
    service: String,
    max_age_ns: u64,
    max_drain: usize,
    counters: SubscriberCounters,
    _msg: PhantomData<T>,
}

impl<T: Message> core::fmt::Debug for Subscriber<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Subscriber")
            .field("service", &self.service)
            .field("max_age_ns", &self.max_age_ns)
            .field("counters", &self.counters)
            .finish()
    }
}

impl<T: Message> Subscriber<T> {
    /// Takes every sample available now (at most `max_drain`) without
    /// blocking, validates each at `now_ns` (CLOCK_MONOTONIC ns) and returns
    /// the valid one with the newest timestamp, or `None` if no valid sample
    /// arrived since the last call. Invalid and stale samples are counted and
    /// discarded; the caller keeps its last safe value on `None`.
    ///
    /// Reading a sample a foreign process wrote is sound for any bytes: the
    /// message types hold only integers and floats, for which every bit
    /// pattern is a valid value.
    pub fn latest(&mut self, now_ns: u64) -> Option<T> {
        let mut best: Option<T> = None;
        for _ in 0..self.max_drain {
            let msg = match self.port.receive() {
                Ok(Some(sample)) => *sample.payload(),
                Ok(None) => break,
                Err(_) => {
                    self.counters.receive_errors += 1;
                    break;
                }
            };
            self.counters.received += 1;
            match msg.validate(now_ns, self.max_age_ns) {
                Ok(()) => {
                    if let Some(b) = &best {
                        self.counters.superseded += 1;
                        if msg.timestamp_ns() < b.timestamp_ns() {
                            continue;
                        }
                    }
                    best = Some(msg);
                }
                Err(e) => {
                    let reason = e.reason();
                    self.counters.by_reason[reason.index()] += 1;
                    if reason == RejectReason::Stale {
                        self.counters.stale += 1;
                    } else {
                        self.counters.rejected += 1;
                    }
                }
            }
        }
        best
    }

    /// The counters since creation.
    #[must_use]
    pub fn counters(&self) -> SubscriberCounters {
        self.counters
    }

    /// The full service name.
    #[must_use]
    pub fn service(&self) -> &str {
        &self.service
    }

    /// The largest accepted message age, ns.
    #[must_use]
    pub fn max_age_ns(&self) -> u64 {
        self.max_age_ns
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{GestureMsg, RobotCommandMsg, RobotStateMsg};

    fn transport(prefix: &str, node: &str) -> Transport {
        let name = format!("perimo-test-{node}-{}", std::process::id());
        Transport::new(&name, TransportConfig::with_prefix(prefix)).unwrap()
    }

    fn prefix(test: &str) -> String {
        format!("perimo/test-ipc-{}-{test}", std::process::id())
    }

    /// The robot protocol's services take one publisher: a second one, from
    /// another node, is refused naming the first node and its pid; once the
    /// first is gone the slot is free. Other services take several.
    #[test]
    fn a_robot_service_takes_one_publisher_and_names_the_owner() {
        let p = prefix("owned");
        let a = transport(&p, "owner");
        let b = transport(&p, "second");
        let first = a.publisher::<RobotCommandMsg>().unwrap();
        // A subscriber opens the service all the same.
        let _sub = b.subscriber::<RobotCommandMsg>(1_000_000).unwrap();
        match b.publisher::<RobotCommandMsg>() {
            Err(TransportError::Owned { service, owner }) => {
                assert_eq!(service, format!("{p}/robot/command"));
                let owner = owner.expect("the owner is known");
                let expected = format!(
                    "node \"perimo-test-owner-{0}\" (pid {0})",
                    std::process::id()
                );
                assert_eq!(owner, expected);
            }
            other => panic!("{other:?}"),
        }
        let e = b.publisher::<RobotCommandMsg>().unwrap_err().to_string();
        assert!(e.contains("already has its one publisher"), "{e}");
        drop(first);
        b.publisher::<RobotCommandMsg>().unwrap();
        // Independent services: the state has its own slot.
        let _state = a.publisher::<RobotStateMsg>().unwrap();
        assert!(b.publisher::<RobotStateMsg>().is_err());
        // Not the robot protocol: two publishers.
        let _g1 = a.publisher::<GestureMsg>().unwrap();
        let _g2 = b.publisher::<GestureMsg>().unwrap();
    }

    /// iceoryx2 fixes max_publishers at creation and checks only "at least"
    /// on open: asking for 2 where 1 exists fails, asking for 1 where 2
    /// exist succeeds (and would admit two owners), so a robot service
    /// created elsewhere with more slots is refused.
    #[test]
    fn a_robot_service_with_more_publisher_slots_is_refused() {
        // Created by us (1 slot), opened by a tool that wants 2: iceoryx2 refuses.
        let p = prefix("slots-ours");
        let ours = transport(&p, "ours");
        let _pub = ours.publisher::<RobotStateMsg>().unwrap();
        let name = ServiceName::new(&format!("{p}/robot/state")).unwrap();
        let opened = ours
            .node
            .service_builder(&name)
            .publish_subscribe::<RobotStateMsg>()
            .max_publishers(2)
            .open_or_create();
        assert!(
            matches!(
                opened,
                Err(iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                    iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError::DoesNotSupportRequestedAmountOfPublishers
                ))
            ),
            "{:?}",
            opened.err()
        );

        // Created by another tool with 2 slots (and room for all else perimo
        // asks for): opening it
        // for 1 would succeed in iceoryx2, so perimo checks and refuses.
        let p = prefix("slots-foreign");
        let foreign = transport(&p, "foreign");
        let name = ServiceName::new(&format!("{p}/robot/command")).unwrap();
        let _service = foreign
            .node
            .service_builder(&name)
            .publish_subscribe::<RobotCommandMsg>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(8)
            .max_subscribers(16)
            .max_nodes(32)
            .max_publishers(2)
            .create()
            .unwrap();
        let t = transport(&p, "perimo");
        for e in [
            t.publisher::<RobotCommandMsg>().unwrap_err(),
            t.subscriber::<RobotCommandMsg>(1_000_000).unwrap_err(),
        ] {
            assert!(
                matches!(
                    e,
                    TransportError::NotSinglePublisher {
                        max_publishers: 2,
                        ..
                    }
                ),
                "{e:?}"
            );
        }
    }
}
