// PLACEHOLDER: empty until the retrieval work lands.
