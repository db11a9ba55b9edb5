//! [`Layout`]: a state vector of named blocks, each a range of named components.
//!
//! A component's full name is its block's name and its own, joined by a dot (`q.Hp_FE_l`,
//! `int_tau.Hp_FE_l`). A block is either a list of components or a whole layout nested under
//! the block's name, its components offset by the block's start and their names prefixed
//! (`ctrl.int_tau.Hp_FE_l`). The controller's states and the closed loop's state are both
//! such layouts, the first nested in the second.
//!
//! This module imports nothing from the crate, and every layer may import it (ARCHITECTURE.md,
//! "Import rule"). Names are looked up at setup and in error messages, never on the hot path:
//! the code that reads a state slices it by the ranges [`Layout::push_block`] returned.

use std::ops::Range;

/// A state vector of named blocks: names, lookups and offsets of its components.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Layout {
    blocks: Vec<Block>,
    len: usize,
}

/// One named block and its place in the vector.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Block {
    name: String,
    range: Range<usize>,
    content: Content,
}

/// What a block holds.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Content {
    /// Its components' names, without the block's.
    Components(Vec<String>),
    /// A layout, whose names are prefixed with the block's.
    Nested(Layout),
}

impl Layout {
    /// An empty layout.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends a block `name` of the given components; their full names are
    /// `name.<component>`. Returns the block's range.
    pub fn push_block<S: Into<String>>(
        &mut self,
        name: &str,
        components: impl IntoIterator<Item = S>,
    ) -> Range<usize> {
        let components: Vec<String> = components.into_iter().map(Into::into).collect();
        let n = components.len();
        self.push(name, n, Content::Components(components))
    }

    /// Appends a whole layout as a block `name`: its components follow, in its order, with the
    /// names `name.<its name>`. Returns the block's range.
    pub fn push_nested(&mut self, name: &str, inner: Layout) -> Range<usize> {
        let n = inner.len();
        self.push(name, n, Content::Nested(inner))
    }

    fn push(&mut self, name: &str, n: usize, content: Content) -> Range<usize> {
        let range = self.len..self.len + n;
        self.len += n;
        self.blocks.push(Block {
            name: name.to_string(),
            range: range.clone(),
            content,
        });
        range
    }

    /// The number of components.
    #[must_use]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The range of the block `name` (empty for a block without components); `None` if there is
    /// no such block. Blocks of a nested layout are not searched.
    #[must_use]
    pub fn block(&self, name: &str) -> Option<Range<usize>> {
        self.find(name).map(|b| b.range.clone())
    }

    /// The layout nested as the block `name`, if that block is one.
    #[must_use]
    pub fn nested(&self, name: &str) -> Option<&Layout> {
        match &self.find(name)?.content {
            Content::Nested(inner) => Some(inner),
            Content::Components(_) => None,
        }
    }

    /// The blocks' names and ranges, in order.
    pub fn blocks(&self) -> impl Iterator<Item = (&str, Range<usize>)> {
        self.blocks
            .iter()
            .map(|b| (b.name.as_str(), b.range.clone()))
    }

    fn find(&self, name: &str) -> Option<&Block> {
        self.blocks.iter().find(|b| b.name == name)
    }

    /// The full name of component `i`.
    #[must_use]
    pub fn name(&self, i: usize) -> Option<String> {
        let b = self.blocks.iter().find(|b| b.range.contains(&i))?;
        let local = i - b.range.start;
        let rest = match &b.content {
            Content::Components(c) => c[local].clone(),
            Content::Nested(inner) => inner.name(local)?,
        };
        Some(format!("{}.{rest}", b.name))
    }

    /// All full names, in order.
    #[must_use]
    pub fn names(&self) -> Vec<String> {
        let mut out = Vec::with_capacity(self.len);
        self.push_names("", &mut out);
        out
    }

    fn push_names(&self, prefix: &str, out: &mut Vec<String>) {
        for b in &self.blocks {
            let prefix = format!("{prefix}{}.", b.name);
            match &b.content {
                Content::Components(c) => out.extend(c.iter().map(|s| format!("{prefix}{s}"))),
                Content::Nested(inner) => inner.push_names(&prefix, out),
            }
        }
    }

    /// The index of a component by its full name.
    #[must_use]
    pub fn index(&self, name: &str) -> Option<usize> {
        self.blocks.iter().find_map(|b| {
            let rest = name.strip_prefix(b.name.as_str())?.strip_prefix('.')?;
            let local = match &b.content {
                Content::Components(c) => c.iter().position(|s| s == rest)?,
                Content::Nested(inner) => inner.index(rest)?,
            };
            Some(b.range.start + local)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controller() -> Layout {
        let mut l = Layout::new();
        assert_eq!(l.push_block("int_theta", ["A", "B"]), 0..2);
        assert_eq!(l.push_block("filter_tau", Vec::<String>::new()), 2..2);
        assert_eq!(l.push_block("int_tau", ["B"]), 2..3);
        l
    }

    fn closed_loop() -> Layout {
        let mut l = Layout::new();
        assert_eq!(l.push_block("q", ["A", "B", "C"]), 0..3);
        assert_eq!(l.push_block("gamma", ["m"]), 3..4);
        assert_eq!(l.push_nested("ctrl", controller()), 4..7);
        assert_eq!(l.push_block("tail", ["x"]), 7..8);
        l
    }

    #[test]
    fn names_are_block_dot_component_in_order() {
        let l = controller();
        assert_eq!(l.len(), 3);
        assert_eq!(l.names(), ["int_theta.A", "int_theta.B", "int_tau.B"]);
        assert_eq!(l.name(2).as_deref(), Some("int_tau.B"));
        assert_eq!(l.name(3), None);
    }

    #[test]
    fn a_nested_layout_is_offset_and_prefixed() {
        let l = closed_loop();
        assert_eq!(l.len(), 8);
        assert_eq!(l.block("ctrl"), Some(4..7));
        assert_eq!(l.nested("ctrl"), Some(&controller()));
        assert_eq!(l.nested("q"), None);
        assert_eq!(
            l.names(),
            [
                "q.A",
                "q.B",
                "q.C",
                "gamma.m",
                "ctrl.int_theta.A",
                "ctrl.int_theta.B",
                "ctrl.int_tau.B",
                "tail.x"
            ]
        );
        assert_eq!(l.index("ctrl.int_tau.B"), Some(6));
        assert_eq!(l.name(5).as_deref(), Some("ctrl.int_theta.B"));
        // The inner layout's blocks are its own, not the outer one's.
        assert_eq!(l.block("int_tau"), None);
        assert_eq!(l.index("int_tau.B"), None);
        // Twice nested: the offsets add up.
        let mut outer = Layout::new();
        outer.push_block("head", ["h"]);
        assert_eq!(outer.push_nested("sys", l), 1..9);
        assert_eq!(outer.index("sys.ctrl.int_tau.B"), Some(7));
        assert_eq!(outer.name(7).as_deref(), Some("sys.ctrl.int_tau.B"));
    }

    #[test]
    fn index_and_name_round_trip() {
        let l = closed_loop();
        for (i, n) in l.names().iter().enumerate() {
            assert_eq!(l.index(n), Some(i), "{n}");
            assert_eq!(l.name(i).as_deref(), Some(n.as_str()));
        }
        for missing in [
            "",
            "q",
            "q.",
            "q.D",
            "ctrl",
            "ctrl.int_tau.A",
            "qq.A",
            "x.q.A",
        ] {
            assert_eq!(l.index(missing), None, "{missing}");
        }
    }

    #[test]
    fn empty_blocks_have_a_place_but_no_names() {
        let l = controller();
        assert_eq!(l.block("filter_tau"), Some(2..2));
        assert_eq!(l.block("absent"), None);
        assert_eq!(
            l.blocks().collect::<Vec<_>>(),
            [("int_theta", 0..2), ("filter_tau", 2..2), ("int_tau", 2..3)]
        );
        let mut e = Layout::new();
        assert!(e.is_empty() && e.names().is_empty());
        assert_eq!(e.push_nested("ctrl", Layout::new()), 0..0);
        assert_eq!(e.push_block("q", ["A"]), 0..1);
        assert_eq!((e.len(), e.block("ctrl")), (1, Some(0..0)));
        assert_eq!(e.names(), ["q.A"]);
        assert_eq!(e.name(0).as_deref(), Some("q.A"));
    }

    #[test]
    fn a_block_name_may_prefix_another() {
        let mut l = Layout::new();
        l.push_block("a", ["b.x"]);
        l.push_block("a.b", ["y"]);
        assert_eq!(l.index("a.b.x"), Some(0));
        assert_eq!(l.index("a.b.y"), Some(1));
    }
}
