# Reference values for tests/markovtest/test_chain_uncertainty.py.
#
# R 4.2 with Debian's r-cran-markovchain (0.9.1): multinomialConfidenceIntervals (the
# Sison-Glaz intervals of the MultinomialCI package, as markovchain's own C++ code), the
# n-step transition matrix mc^n and steadyStates (one row per recurrent class), on the
# sequences written by markovchain_reference.R (read from this directory) and on small
# count tables given here (row names are the from-states; counts of "small" are low, "two"
# has two closed classes).
#
#   apt-get install r-cran-markovchain
#   cd tests/markovtest/reference && Rscript chain_uncertainty_reference.R
#
# Writes chain_uncertainty_reference.csv: dataset, quantity (lower, upper, step3,
# steady), from (the from-state, or the recurrent class for steady), to, value.
suppressMessages(library(markovchain))
tables <- list()
for (name in c("rain", "preproglucacon", "sales_A", "heartsteps_user8")) {
  x <- read.csv(paste0(name, ".csv"), colClasses = "character")$x
  tables[[name]] <- createSequenceMatrix(x)
}
lab <- c("a", "b", "c")
tables$small <- matrix(c(5, 3, 2, 1, 0, 4, 0, 2, 1), 3, byrow = TRUE,
                       dimnames = list(lab, lab))
lab <- c("a", "b", "c", "d")
tables$two <- matrix(c(1, 1, 0, 0, 3, 7, 0, 0, 0, 0, 1, 4, 0, 0, 3, 2), 4, byrow = TRUE,
                     dimnames = list(lab, lab))
rows <- list()
add <- function(dataset, quantity, m) {
  for (i in seq_len(nrow(m))) for (j in seq_len(ncol(m)))
    rows[[length(rows) + 1]] <<- data.frame(dataset = dataset, quantity = quantity,
      from = rownames(m)[i], to = colnames(m)[j], value = sprintf("%.12g", m[i, j]))
}
for (name in names(tables)) {
  n <- tables[[name]]
  n <- n[rowSums(n) > 0, , drop = FALSE]          # contexts never left have no row
  p <- n / rowSums(n)
  ci <- multinomialConfidenceIntervals(p, n, 0.95)
  dimnames(ci$lowerEndpointMatrix) <- dimnames(p)
  dimnames(ci$upperEndpointMatrix) <- dimnames(p)
  add(name, "lower", ci$lowerEndpointMatrix)
  add(name, "upper", ci$upperEndpointMatrix)
  if (nrow(n) == ncol(n)) {                        # every state is left: a chain
    mc <- new("markovchain", states = rownames(p), transitionMatrix = unclass(p))
    add(name, "step3", (mc^3)@transitionMatrix)
    st <- steadyStates(mc)
    rownames(st) <- seq_len(nrow(st)) - 1L
    add(name, "steady", st)
  }
}
write.csv(do.call(rbind, rows), "chain_uncertainty_reference.csv", row.names = FALSE,
          quote = FALSE)
