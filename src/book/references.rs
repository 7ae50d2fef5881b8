//! The papers and books each method comes from: `{{#cite <key>}}` on a page renders a link to
//! the entry on the references page, and `{{#references}}` renders the list there. An unknown
//! key fails the build, so a page cannot cite a missing entry.

/// One entry of the references page.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reference {
    /// The key pages cite it by.
    pub key: &'static str,
    /// How a citation reads ("Williams 1992").
    pub short: &'static str,
    /// The full entry (Markdown).
    pub full: &'static str,
    /// Where a reader finds it: a DOI (`10.…`, linked through doi.org) or a URL; empty where
    /// the work has neither (a book in print only).
    pub link: &'static str,
}

/// Every entry, in the order of the references page.
pub const REFERENCES: &[Reference] = &[
    Reference {
        key: "bellman1957",
        short: "Bellman 1957",
        full: "R. Bellman. *Dynamic Programming.* Princeton University Press, 1957.",
        link: "",
    },
    Reference {
        key: "howard1960",
        short: "Howard 1960",
        full: "R. A. Howard. *Dynamic Programming and Markov Processes.* MIT Press, 1960.",
        link: "",
    },
    Reference {
        key: "sutton2018",
        short: "Sutton and Barto 2018",
        full: "R. S. Sutton and A. G. Barto. *Reinforcement Learning: An Introduction*, second edition. MIT Press, 2018.",
        link: "http://incompleteideas.net/book/the-book-2nd.html",
    },
    Reference {
        key: "sutton1988",
        short: "Sutton 1988",
        full: "R. S. Sutton. Learning to predict by the methods of temporal differences. *Machine Learning* 3:9–44, 1988.",
        link: "10.1007/BF00115009",
    },
    Reference {
        key: "rummery1994",
        short: "Rummery and Niranjan 1994",
        full: "G. A. Rummery and M. Niranjan. On-line Q-learning using connectionist systems. Technical report CUED/F-INFENG/TR 166, Cambridge University Engineering Department, 1994.",
        link: "https://citeseerx.ist.psu.edu/viewdoc/summary?doi=10.1.1.17.2539",
    },
    Reference {
        key: "watkins1992",
        short: "Watkins and Dayan 1992",
        full: "C. J. C. H. Watkins and P. Dayan. Q-learning. *Machine Learning* 8:279–292, 1992.",
        link: "10.1007/BF00992698",
    },
    Reference {
        key: "mnih2015",
        short: "Mnih et al. 2015",
        full: "V. Mnih et al. Human-level control through deep reinforcement learning. *Nature* 518:529–533, 2015.",
        link: "10.1038/nature14236",
    },
    Reference {
        key: "vanhasselt2016",
        short: "van Hasselt et al. 2016",
        full: "H. van Hasselt, A. Guez and D. Silver. Deep reinforcement learning with double Q-learning. *AAAI*, 2016.",
        link: "10.1609/aaai.v30i1.10295",
    },
    Reference {
        key: "wang2016",
        short: "Wang et al. 2016",
        full: "Z. Wang, T. Schaul, M. Hessel, H. van Hasselt, M. Lanctot and N. de Freitas. Dueling network architectures for deep reinforcement learning. *ICML*, 2016.",
        link: "https://proceedings.mlr.press/v48/wangf16.html",
    },
    Reference {
        key: "williams1992",
        short: "Williams 1992",
        full: "R. J. Williams. Simple statistical gradient-following algorithms for connectionist reinforcement learning. *Machine Learning* 8:229–256, 1992.",
        link: "10.1007/BF00992696",
    },
    Reference {
        key: "mnih2016",
        short: "Mnih et al. 2016",
        full: "V. Mnih et al. Asynchronous methods for deep reinforcement learning. *ICML*, 2016.",
        link: "https://proceedings.mlr.press/v48/mniha16.html",
    },
    Reference {
        key: "schulman2016",
        short: "Schulman et al. 2016",
        full: "J. Schulman, P. Moritz, S. Levine, M. Jordan and P. Abbeel. High-dimensional continuous control using generalized advantage estimation. *ICLR*, 2016.",
        link: "https://arxiv.org/abs/1506.02438",
    },
    Reference {
        key: "schulman2017",
        short: "Schulman et al. 2017",
        full: "J. Schulman, F. Wolski, P. Dhariwal, A. Radford and O. Klimov. Proximal policy optimization algorithms. arXiv:1707.06347, 2017.",
        link: "https://arxiv.org/abs/1707.06347",
    },
    Reference {
        key: "huang2022",
        short: "Huang et al. 2022",
        full: "S. Huang, R. F. J. Dossa, C. Ye, J. Braga, D. Chakraborty, K. Mehta and J. G. M. Araújo. CleanRL: high-quality single-file implementations of deep reinforcement learning algorithms. *Journal of Machine Learning Research* 23(274):1–18, 2022.",
        link: "https://jmlr.org/papers/v23/21-1342.html",
    },
    Reference {
        key: "raffin2021",
        short: "Raffin et al. 2021",
        full: "A. Raffin, A. Hill, A. Gleave, A. Kanervisto, M. Ernestus and N. Dormann. Stable-Baselines3: reliable reinforcement learning implementations. *Journal of Machine Learning Research* 22(268):1–8, 2021.",
        link: "https://jmlr.org/papers/v22/20-1364.html",
    },
    Reference {
        key: "raffin2020",
        short: "Raffin 2020",
        full: "A. Raffin. RL Baselines3 Zoo. GitHub repository, 2020.",
        link: "https://github.com/DLR-RM/rl-baselines3-zoo",
    },
    Reference {
        key: "raffin2022",
        short: "Raffin et al. 2022",
        full: "A. Raffin, J. Kober and F. Stulp. Smooth exploration for robotic reinforcement learning. *Proceedings of the 5th Conference on Robot Learning*, PMLR 164, 2022.",
        link: "https://arxiv.org/abs/2005.05719",
    },
    Reference {
        key: "thompson1933",
        short: "Thompson 1933",
        full: "W. R. Thompson. On the likelihood that one unknown probability exceeds another in view of the evidence of two samples. *Biometrika* 25:285–294, 1933.",
        link: "10.1093/biomet/25.3-4.285",
    },
    Reference {
        key: "lai1985",
        short: "Lai and Robbins 1985",
        full: "T. L. Lai and H. Robbins. Asymptotically efficient adaptive allocation rules. *Advances in Applied Mathematics* 6:4–22, 1985.",
        link: "10.1016/0196-8858(85)90002-8",
    },
    Reference {
        key: "auer2002",
        short: "Auer et al. 2002",
        full: "P. Auer, N. Cesa-Bianchi and P. Fischer. Finite-time analysis of the multiarmed bandit problem. *Machine Learning* 47:235–256, 2002.",
        link: "10.1023/A:1013689704352",
    },
    Reference {
        key: "alshiekh2018",
        short: "Alshiekh et al. 2018",
        full: "M. Alshiekh, R. Bloem, R. Ehlers, B. Könighofer, S. Niekum and U. Topcu. Safe reinforcement learning via shielding. *AAAI*, 2018.",
        link: "10.1609/aaai.v32i1.11797",
    },
    Reference {
        key: "ng1999",
        short: "Ng et al. 1999",
        full: "A. Y. Ng, D. Harada and S. Russell. Policy invariance under reward transformations: theory and application to reward shaping. *ICML*, 1999.",
        link: "https://dl.acm.org/doi/10.5555/645528.657613",
    },
    Reference {
        key: "towers2024",
        short: "Towers et al. 2024",
        full: "M. Towers et al. Gymnasium: a standard interface for reinforcement learning environments. arXiv:2407.17032, 2024.",
        link: "https://arxiv.org/abs/2407.17032",
    },
];

/// The HTML id of an entry on the references page.
pub fn anchor(key: &str) -> String {
    format!("ref-{key}")
}

/// `{{#cite <key>}}`: a link to the entry on the references page.
pub fn cite(key: &str) -> Result<String, String> {
    let r = REFERENCES
        .iter()
        .find(|r| r.key == key)
        .ok_or_else(|| format!("no reference {key:?} (see src/book/references.rs)"))?;
    Ok(format!("[{}](references.md#{})", r.short, anchor(r.key)))
}

/// A reference's link as it follows the entry: a DOI through doi.org, a URL as itself.
fn link(l: &str) -> String {
    if l.is_empty() {
        String::new()
    } else if l.starts_with("10.") {
        format!(" [doi:{l}](https://doi.org/{l})")
    } else {
        format!(" <{l}>")
    }
}

/// `{{#references}}`: the list, one anchored entry per line.
pub fn list() -> String {
    REFERENCES
        .iter()
        .map(|r| {
            format!(
                "- <span id=\"{}\"></span>{}{}\n",
                anchor(r.key),
                r.full,
                link(r.link)
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn citations_link_to_their_entry_and_unknown_keys_fail() {
        assert_eq!(
            cite("williams1992").unwrap(),
            "[Williams 1992](references.md#ref-williams1992)"
        );
        assert!(cite("nobody2000").is_err());
        let keys: std::collections::BTreeSet<_> = REFERENCES.iter().map(|r| r.key).collect();
        assert_eq!(keys.len(), REFERENCES.len(), "keys are unique");
        assert!(list().contains("<span id=\"ref-ng1999\"></span>A. Y. Ng"));
        assert!(
            list().contains(" [doi:10.1038/nature14236](https://doi.org/10.1038/nature14236)\n")
        );
        let unlinked: Vec<&str> = REFERENCES
            .iter()
            .filter(|r| r.link.is_empty())
            .map(|r| r.key)
            .collect();
        // Only the two books in print have no DOI or URL.
        assert_eq!(unlinked, ["bellman1957", "howard1960"]);
    }
}
