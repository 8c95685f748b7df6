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
use iceoryx2::port::{LoanError, SendError};
use iceoryx2::prelude::{CallbackProgression, NodeName, ServiceName, SignalHandlingMode};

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
    /// Publishers per service; default 2 (iceoryx2's default).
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
    ) -> Result<
        (
            String,
            iceoryx2::service::port_factory::publish_subscribe::PortFactory<IpcService, T, ()>,
        ),
        TransportError,
    > {
        let service = self.service_name::<T>();
        let name =
            ServiceName::new(&service).map_err(|source| TransportError::InvalidServiceName {
                name: service.clone(),
                source,
            })?;
        let c = &self.config;
        let factory = self
            .node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(c.subscriber_buffer_size.max(1))
            .history_size(c.history_size)
            .max_publishers(c.max_publishers.max(1))
            .max_subscribers(c.max_subscribers.max(1))
            .max_nodes(c.max_nodes.max(1))
            .open_or_create()
            .map_err(|source| TransportError::Service {
                service: service.clone(),
                source,
            })?;
        Ok((service, factory))
    }

    /// Creates a publisher for `T` on `{prefix}/{T::SERVICE}`.
    pub fn publisher<T: Message>(&self) -> Result<Publisher<T>, TransportError> {
        let (service, factory) = self.open_service::<T>()?;
        let port = factory
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create()
            .map_err(|source| TransportError::Publisher {
                service: service.clone(),
                source,
            })?;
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
