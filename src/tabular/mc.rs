//! Every-visit Monte-Carlo control on Blackjack (filled in below).
