# Identification stage ([identification]): friction and mechanical parameters per condition.
